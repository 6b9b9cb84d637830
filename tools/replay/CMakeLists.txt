# wmr-replay: candump -L log -> bus with absolute monotonic deadlines; --through-firmware regression replay.
add_library(wmr_replay_core STATIC replay_core.cpp)
wmr_host_target(wmr_replay_core)
target_link_libraries(wmr_replay_core PUBLIC wmr_canlog wmr_hal_protocol)

add_executable(wmr-replay wmr_replay.cpp through_firmware.cpp)
wmr_host_target(wmr-replay)
target_link_libraries(wmr-replay PRIVATE wmr_replay_core wmr_tools_bus)
