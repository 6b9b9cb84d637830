# The 50 Hz firmware runtime: the clock-free cycle (wmr_runtime) and the real-time / lockstep loop
# around it (wmr-firmware). Built under the firmware rules, including the bus backends it links.
add_library(wmr_runtime STATIC firmware_cycle.cpp)
target_include_directories(wmr_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_runtime PUBLIC wmr_firmware wmr_supervisor wmr_hal_protocol)
wmr_firmware_target(wmr_runtime)
