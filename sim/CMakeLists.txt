# Host-side plant emulator (full WMR dynamics, drivers, localisation). Never linked into firmware.
add_library(wmr_sim STATIC
  rng.cpp
  plant_params.cpp
  wmr_model.cpp
  plant.cpp
  config.cpp
  closed_loop.cpp
  online_metrics.cpp
  scenario.cpp
  robot_config_host.cpp)
target_include_directories(wmr_sim PUBLIC ${PROJECT_SOURCE_DIR})
# wmr_hal_protocol: the wire quantisation of firmware/runtime/pose_wire.hpp (header-only) uses its codec.
target_link_libraries(wmr_sim PUBLIC wmr_firmware wmr_config wmr_hal_protocol wmr_hal_util Eigen3::Eigen)
wmr_host_target(wmr_sim)

add_executable(wmr-sim wmr_sim_main.cpp)
target_link_libraries(wmr-sim PRIVATE wmr_sim)
target_compile_definitions(wmr-sim PRIVATE WMR_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/plot/plot_run.py")
wmr_host_target(wmr-sim)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/CMakeLists.txt)
  add_subdirectory(node)
endif()

