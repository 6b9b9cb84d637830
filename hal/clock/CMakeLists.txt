# hal/clock: the Clock interface, SteadyClock (CLOCK_MONOTONIC, absolute sleeps), ManualClock (lockstep/tests).
add_library(wmr_hal_clock STATIC clock.cpp)
target_include_directories(wmr_hal_clock PUBLIC ${PROJECT_SOURCE_DIR})
wmr_firmware_target(wmr_hal_clock)
