# Benchmarks (Google Benchmark): timing lives here, never in pass/fail tests.
add_executable(wmr_bench_control bench_control.cpp)
wmr_host_target(wmr_bench_control)
target_link_libraries(wmr_bench_control PRIVATE wmr_firmware benchmark::benchmark)

# The bus's floor under a lockstep cycle: two processes exchanging a native lockstep cycle's frames and
# nothing else (bench/hil_ratio.py runs it beside the real lockstep run).
add_executable(wmr-bus-pingpong bus_pingpong.cpp)
wmr_host_target(wmr-bus-pingpong)
target_link_libraries(wmr-bus-pingpong PRIVATE wmr_runtime wmr_hal_can wmr_hal_clock wmr_hal_protocol wmr_hal_util)
# Works and fails as documented (functional, in a private network namespace; timing is never asserted).
if(WMR_BUILD_TESTS)
  add_test(NAME bench_bus_pingpong
    COMMAND sh ${PROJECT_SOURCE_DIR}/tests/replay/in_netns.sh ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/bus_pingpong_check.py
            --pingpong $<TARGET_FILE:wmr-bus-pingpong>)
  set_tests_properties(bench_bus_pingpong PROPERTIES LABELS "bench;hil" SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL ON)
endif()

# Closed-loop driver for instruction counts of the control step (bench/step_instructions.py, callgrind).
add_executable(wmr-step-driver step_driver.cpp)
wmr_host_target(wmr-step-driver)
target_link_libraries(wmr-step-driver PRIVATE wmr_sim wmr_hal_util)
# Instructions per control step under callgrind (deterministic, but they depend on glibc's libm and the
# CPU's ifunc variants, so this is a `bench` test with a generous margin over this tree's reference
# machine: SOFBC 1,254 and OFBC 555 per step with the x86-64-v3 copy of the step (WMR_STEP_CLONES), from
# 1,335 and 615 with the baseline copy, 1,572 and 753 before the inline tanh and the double-angle
# trajectory, 1,760 and 961 before that). Skipped without valgrind.
if(WMR_BUILD_TESTS)
  add_test(NAME bench_step_instructions
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/step_instructions.py $<TARGET_FILE:wmr-step-driver>
            --max-sofbc 1400 --max-ofbc 750)
  set_tests_properties(bench_step_instructions PROPERTIES LABELS bench SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()
# wmr-campaign throughput against plain wmr-sim runs (Scenario 1), 10,000 runs on 2 cores projected, and the
# peak RSS of wmr-sim --tf 14000. Prints numbers; timing never fails it.
if(WMR_BUILD_TESTS AND TARGET wmr-campaign AND TARGET wmr-sim)
  add_test(NAME bench_campaign_throughput
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/campaign_throughput.py --sim $<TARGET_FILE:wmr-sim>
            --campaign $<TARGET_FILE:wmr-campaign>)
  set_tests_properties(bench_campaign_throughput PROPERTIES LABELS bench TIMEOUT 900)
endif()
# The engine against a reference build tree (cmake -DWMR_REFERENCE_BUILD=/path/to/old/build/release):
# wmr-sim's logs byte-identical for s1, s2 and ofbc (fails otherwise) and the speed ratios printed
# (bench/engine_ratio.py; timing never fails it). Not added without a reference build.
# Or -DWMR_REFERENCE_COMMIT=REV (e.g. 2484fe4): the test builds REV beside (engine_ratio.py --old-commit,
# in its work folder; the first run builds three targets, later runs reuse them).
set(WMR_REFERENCE_BUILD "" CACHE PATH "a build tree of an earlier commit, for bench_engine_ratio")
set(WMR_REFERENCE_COMMIT "" CACHE STRING "a commit to build beside, for bench_engine_ratio")
if(WMR_BUILD_TESTS AND TARGET wmr-sim AND (WMR_REFERENCE_BUILD OR WMR_REFERENCE_COMMIT))
  if(WMR_REFERENCE_BUILD)
    set(wmr_reference --old ${WMR_REFERENCE_BUILD})
  else()
    set(wmr_reference --old-commit ${WMR_REFERENCE_COMMIT})
  endif()
  add_test(NAME bench_engine_ratio
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine_ratio.py ${wmr_reference} --new ${CMAKE_BINARY_DIR}
            --work ${CMAKE_CURRENT_BINARY_DIR}/engine_ratio --repeat 3)
  set_tests_properties(bench_engine_ratio PROPERTIES LABELS bench SKIP_RETURN_CODE 77 TIMEOUT 1800)
endif()
