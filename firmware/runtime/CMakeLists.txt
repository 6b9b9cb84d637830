# The 50 Hz firmware runtime: the clock-free cycle and the real-time / lockstep loop (wmr_runtime), and
# the wmr-firmware executable. Built under the firmware rules, including the bus backends it links.
add_library(wmr_runtime STATIC firmware_cycle.cpp runtime_loop.cpp cycle_log.cpp)
target_include_directories(wmr_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_runtime PUBLIC wmr_firmware wmr_supervisor wmr_hal_protocol wmr_hal_clock)
wmr_firmware_target(wmr_runtime)

if(TARGET wmr_hal_can AND EXISTS ${PROJECT_SOURCE_DIR}/hal/can/bus_factory.hpp)
  add_executable(wmr-firmware wmr_firmware_main.cpp)
  target_link_libraries(wmr-firmware PRIVATE wmr_runtime wmr_config wmr_hal_can wmr_hal_util)
  wmr_firmware_target(wmr-firmware)
endif()
