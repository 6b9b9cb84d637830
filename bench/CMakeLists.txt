# Benchmarks (Google Benchmark): timing lives here, never in pass/fail tests.
add_executable(wmr_bench_control bench_control.cpp)
wmr_host_target(wmr_bench_control)
target_link_libraries(wmr_bench_control PRIVATE wmr_firmware benchmark::benchmark)

# Closed-loop driver for instruction counts of the control step (bench/step_instructions.py, callgrind).
add_executable(wmr-step-driver step_driver.cpp)
wmr_host_target(wmr-step-driver)
target_link_libraries(wmr-step-driver PRIVATE wmr_sim wmr_hal_util)
# Instructions per control step under callgrind (deterministic, but they depend on glibc's libm and the
# CPU's ifunc variants, so this is a `bench` test with a generous margin over this tree's reference
# machine: SOFBC 1,295 and OFBC 644 per step, from 1,572 and 753 before the inline tanh and the double-angle
# trajectory, 1,760 and 961 before issue 14). Skipped without valgrind.
if(WMR_BUILD_TESTS)
  add_test(NAME bench_step_instructions
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/step_instructions.py $<TARGET_FILE:wmr-step-driver>
            --max-sofbc 1400 --max-ofbc 750)
  set_tests_properties(bench_step_instructions PROPERTIES LABELS bench SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()
# wmr-campaign throughput against plain wmr-sim runs (Scenario 1), 10,000 runs on 2 cores projected, and the
# peak RSS of wmr-sim --tf 14000 (issue 13). Prints numbers; timing never fails it.
if(WMR_BUILD_TESTS AND TARGET wmr-campaign AND TARGET wmr-sim)
  add_test(NAME bench_campaign_throughput
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/campaign_throughput.py --sim $<TARGET_FILE:wmr-sim>
            --campaign $<TARGET_FILE:wmr-campaign>)
  set_tests_properties(bench_campaign_throughput PROPERTIES LABELS bench TIMEOUT 900)
endif()
