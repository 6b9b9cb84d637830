# wmr-replay: candump -L log -> bus with absolute monotonic deadlines; --through-firmware regression replay
# through firmware/runtime's FirmwareCycle.
add_library(wmr_replay_core STATIC replay_core.cpp)
wmr_host_target(wmr_replay_core)
target_link_libraries(wmr_replay_core PUBLIC wmr_canlog wmr_hal_protocol wmr_drivers)

add_library(wmr_through_firmware STATIC through_firmware.cpp)
wmr_host_target(wmr_through_firmware)
target_link_libraries(wmr_through_firmware PUBLIC wmr_canlog wmr_runtime wmr_config)

add_executable(wmr-replay wmr_replay.cpp)
wmr_host_target(wmr-replay)
target_link_libraries(wmr-replay PRIVATE wmr_replay_core wmr_through_firmware wmr_tools_bus)
