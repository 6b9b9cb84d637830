# Safety supervisor: pure decision logic, built under the firmware rules.
add_library(wmr_supervisor STATIC supervisor.cpp)
target_include_directories(wmr_supervisor PUBLIC ${PROJECT_SOURCE_DIR})
wmr_firmware_target(wmr_supervisor)
