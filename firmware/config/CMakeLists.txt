# Configuration of the robot and its mission (issue 11), robot code (firmware rules).
# Waypoint files -> the program's one WaypointSpline, and the route's feasibility check (h2).
add_library(wmr_waypoint_file STATIC waypoint_file.cpp)
target_include_directories(wmr_waypoint_file PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_waypoint_file PUBLIC wmr_firmware)
wmr_firmware_target(wmr_waypoint_file)
