# wmr-replay: candump -L log -> bus with absolute monotonic deadlines; --through-firmware regression replay.
add_executable(wmr-replay wmr_replay.cpp through_firmware.cpp)
wmr_host_target(wmr-replay)
target_link_libraries(wmr-replay PRIVATE wmr_canlog wmr_tools_bus wmr_hal_protocol)
