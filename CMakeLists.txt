# wmr-sofbc: control core of a differential-drive wheeled mobile robot.
# Data flow by folder: hal/ <- firmware/ (control, runtime) ; sim/ <-> bus <-> firmware ; tools/ around them.
cmake_minimum_required(VERSION 3.20)
project(wmr_sofbc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(WMR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(WMR_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(WMR_BUILD_HOST_TOOLS "Build host-only programs (sim/, tools/)" ON)
option(WMR_STATIC "Link executables fully static (one file to copy to the robot)" OFF)

find_program(WMR_CCACHE ccache)
if(WMR_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${WMR_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${WMR_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(WmrFlags)
# Cross builds (cmake/toolchains/, presets aarch64*): every test in the tree also carries the label `cross`.
if(CMAKE_CROSSCOMPILING)
  set_property(DIRECTORY PROPERTY LABELS cross)
endif()
include(SizeReport)  # target size-report: firmware text/data/bss and stack frames (cmake/SizeReport.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(WMR_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(hal)
add_subdirectory(firmware)
if(WMR_BUILD_HOST_TOOLS)
  add_subdirectory(sim)
  add_subdirectory(tools)
endif()
if(WMR_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(WMR_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ skipped")
  endif()
endif()
