# Benchmarks (Google Benchmark): timing lives here, never in pass/fail tests.
add_executable(wmr_bench_control bench_control.cpp)
wmr_host_target(wmr_bench_control)
target_link_libraries(wmr_bench_control PRIVATE wmr_firmware benchmark::benchmark)
