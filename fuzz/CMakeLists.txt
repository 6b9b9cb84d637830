# Stand-alone fuzzing build (clang + libFuzzer), separate from the main g++ build:
#   cmake -S fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build/fuzz
#   build/fuzz/wmr_canlog_fuzz -max_total_time=60 CORPUS_COPY fuzz/corpus
# CTest wmr_canlog_fuzz (label replay, tests/replay) does this for a short fixed time.
cmake_minimum_required(VERSION 3.20)
project(wmr_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(WMR_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)

add_executable(wmr_canlog_fuzz canlog_fuzz.cpp ${WMR_ROOT}/tools/canlog/canlog.cpp)
target_include_directories(wmr_canlog_fuzz PRIVATE ${WMR_ROOT})
set(WMR_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1)
target_compile_options(wmr_canlog_fuzz PRIVATE ${WMR_FUZZ_FLAGS})
target_link_options(wmr_canlog_fuzz PRIVATE ${WMR_FUZZ_FLAGS})
