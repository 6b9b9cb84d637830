# Unit tests of the plant emulator (sim/), one file per module, plus the Table III scenario regression
# (a few tenths of a second of simulation, so it is label unit as well).
foreach(module rng wmr_model plant config closed_loop scenario_regression)
  wmr_add_gtest(wmr_test_sim_${module} LABELS unit SOURCES ${module}_test.cpp LIBS wmr_sim)
endforeach()
target_compile_definitions(wmr_test_sim_config PRIVATE WMR_SIM_PAPER_CFG="${PROJECT_SOURCE_DIR}/sim/paper_defaults.cfg")
