# Unit tests of the plant emulator (sim/), one file per module, plus the Table III scenario regression.
foreach(module rng wmr_model plant config closed_loop online_metrics scenario_regression)
  wmr_add_gtest(wmr_test_sim_${module} LABELS unit SOURCES ${module}_test.cpp LIBS wmr_sim)
endforeach()
target_compile_definitions(wmr_test_sim_config PRIVATE WMR_SIM_PAPER_CFG="${PROJECT_SOURCE_DIR}/sim/paper_defaults.cfg")
# Sanitizer builds (asan preset: ASan + UBSan, several times slower) run the scenario regression on the
# cheap plant integration (one RK4 step per 20 ms control period instead of twenty 1 ms steps: 20 times
# fewer model evaluations, the same Table III assertions; scenario_regression_test.cpp). The release
# preset runs the paper's 1 ms RK4 plant at full length.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  target_compile_definitions(wmr_test_sim_scenario_regression PRIVATE WMR_SCENARIO_FAST_PLANT=1)
endif()

# metrics.json is what log.csv says: every metric recomputed from the log for each scenario and both
# controllers, metrics.json loaded with a strict JSON parser (no NaN). Full length in release, the first
# 20 s under sanitizers.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND AND TARGET wmr-sim AND NOT CMAKE_CROSSCOMPILING)
  set(WMR_METRICS_TF "")
  if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
    set(WMR_METRICS_TF --tf 20)
  endif()
  add_test(NAME sim_metrics_match_log
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/metrics_check.py --sim $<TARGET_FILE:wmr-sim>
            --work ${CMAKE_CURRENT_BINARY_DIR}/metrics_check ${WMR_METRICS_TF}
            fig3:sofbc fig3:ofbc s1:sofbc s1:ofbc s2:sofbc s2:ofbc)
  set_tests_properties(sim_metrics_match_log PROPERTIES LABELS "unit;fault" TIMEOUT 300)
  # Every JSON file the programs write is strict JSON, on normal and edge inputs (empty run, 1 row,
  # a 5-row plant.csv, 1 firmware cycle), and a failed --stats write fails wmr-firmware.
  if(TARGET wmr-hil-log AND TARGET wmr-firmware)
    add_test(NAME json_outputs_strict
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/json_outputs_check.py --bin-dir ${CMAKE_BINARY_DIR}
              --work ${CMAKE_CURRENT_BINARY_DIR}/json_outputs)
    set_tests_properties(json_outputs_strict PROPERTIES LABELS "unit;fault" TIMEOUT 300)
  endif()
endif()
