# hal/can: CAN bus backends behind wmr::hal::CanBus (can_bus.hpp), built under the firmware rules.
add_library(wmr_hal_can STATIC
  loopback_bus.cpp)
target_include_directories(wmr_hal_can PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_hal_can PUBLIC wmr_hal_can_frame)
find_package(Threads REQUIRED)
target_link_libraries(wmr_hal_can PUBLIC Threads::Threads)
wmr_firmware_target(wmr_hal_can)
