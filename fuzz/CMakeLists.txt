# Stand-alone fuzzing build (clang + libFuzzer), separate from the main g++ build:
#   cmake -S fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build/fuzz
#   build/fuzz/wmr_canlog_fuzz -max_total_time=60 CORPUS_COPY fuzz/corpus
#   build/fuzz/wmr_cycle_fuzz -max_total_time=60 CORPUS_COPY fuzz/corpus_cycle
# The main build builds this tree too (target wmr_fuzz_clang in build/<preset>/fuzz-clang, see
# tests/replay/CMakeLists.txt); CTests wmr_canlog_fuzz and wmr_cycle_fuzz run the harnesses for a short fixed time.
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

# The bus side of the firmware: hal/protocol decoders + runtime::FirmwareCycle::process on arbitrary frame
# sequences (cycle_fuzz.cpp), built from the firmware's own sources. Seeds: fuzz/corpus_cycle/ (valid
# sequences made by make_cycle_seeds.py, so runs start from pose pairs, driver status, e-stops).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
add_executable(wmr_cycle_fuzz cycle_fuzz.cpp
  ${WMR_ROOT}/firmware/runtime/firmware_cycle.cpp
  ${WMR_ROOT}/firmware/supervisor/supervisor.cpp
  ${WMR_ROOT}/firmware/drivers/native_profile.cpp
  ${WMR_ROOT}/firmware/drivers/vesc_profile.cpp
  ${WMR_ROOT}/firmware/drivers/cia402_profile.cpp
  ${WMR_ROOT}/firmware/drivers/cia402_sdo_client.cpp
  ${WMR_ROOT}/firmware/drivers/cia402_nmt_master.cpp
  ${WMR_ROOT}/firmware/drivers/cia402_heartbeat.cpp
  ${WMR_ROOT}/firmware/drivers/cia402_emcy.cpp
  ${WMR_ROOT}/hal/protocol/wmr_protocol.cpp
  ${WMR_ROOT}/hal/protocol/secoc.cpp
  ${WMR_ROOT}/firmware/control/trajectory.cpp
  ${WMR_ROOT}/firmware/control/waypoint_spline.cpp
  ${WMR_ROOT}/firmware/control/sofbc.cpp
  ${WMR_ROOT}/firmware/control/ofbc.cpp
  ${WMR_ROOT}/firmware/control/tracking_controller.cpp)
target_include_directories(wmr_cycle_fuzz PRIVATE ${WMR_ROOT})
# The native profile's authenticated mode (hal/protocol/secoc.cpp): CMAC-AES128 from Debian's libnettle.
find_library(WMR_FUZZ_NETTLE NAMES libnettle.a REQUIRED)
target_link_libraries(wmr_cycle_fuzz PRIVATE Eigen3::Eigen ${WMR_FUZZ_NETTLE})
# The firmware's own rules: no exceptions, no RTTI, Eigen never allocates, no FMA contraction.
target_compile_definitions(wmr_cycle_fuzz PRIVATE EIGEN_NO_MALLOC EIGEN_MPL2_ONLY)
target_compile_options(wmr_cycle_fuzz PRIVATE ${WMR_FUZZ_FLAGS} -fno-exceptions -fno-rtti -ffp-contract=off)
target_link_options(wmr_cycle_fuzz PRIVATE ${WMR_FUZZ_FLAGS})
