# Code that runs on the robot. Built under the firmware rules (cmake/WmrFlags.cmake).
add_library(wmr_firmware STATIC
  control/trajectory.cpp
  control/waypoint_spline.cpp
  control/sofbc.cpp
  control/ofbc.cpp
  control/tracking_controller.cpp)
target_include_directories(wmr_firmware PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_firmware PUBLIC Eigen3::Eigen)
wmr_firmware_target(wmr_firmware)

foreach(dir runtime supervisor config)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
