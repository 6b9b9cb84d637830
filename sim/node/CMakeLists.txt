# The plant emulator as CAN nodes (wmr-emulator) and the HIL log merger (wmr-hil-log). Host-only.
add_library(wmr_sim_node STATIC emulator_node.cpp hil_log.cpp inprocess_pair.cpp ../drivers/vesc_node.cpp)
target_include_directories(wmr_sim_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_sim_node PUBLIC wmr_sim wmr_sim_drivers wmr_runtime wmr_hal_protocol wmr_hal_clock wmr_hal_can)
wmr_host_target(wmr_sim_node)

if(EXISTS ${PROJECT_SOURCE_DIR}/hal/can/bus_factory.hpp)
  add_executable(wmr-emulator wmr_emulator_main.cpp)
  target_link_libraries(wmr-emulator PRIVATE wmr_sim_node)
  wmr_host_target(wmr-emulator)
endif()

add_executable(wmr-hil-log wmr_hil_log_main.cpp)
target_link_libraries(wmr-hil-log PRIVATE wmr_sim_node)
target_compile_definitions(wmr-hil-log PRIVATE WMR_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/plot/plot_run.py")
wmr_host_target(wmr-hil-log)

# wmr-sim runs the vesc / cia402 profiles as the in-process lockstep pair (inprocess_pair.hpp).
target_link_libraries(wmr-sim PRIVATE wmr_sim_node)
