# Emulated motor drivers: one file per concern. Host-only.
add_library(wmr_sim_drivers STATIC canopen_od.cpp canopen_nmt.cpp cia402_drive.cpp cia402_node.cpp)
target_include_directories(wmr_sim_drivers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_sim_drivers PUBLIC wmr_hal_can_frame)
wmr_host_target(wmr_sim_drivers)
