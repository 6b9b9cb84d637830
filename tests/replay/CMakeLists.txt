# Recording and replay: log formats (unit, label replay), third-party readers, bus round trips, fuzzing.
wmr_add_gtest(wmr_test_canlog LABELS replay SOURCES test_canlog.cpp LIBS wmr_canlog)
wmr_add_gtest(wmr_test_replay_core LABELS replay SOURCES test_replay_core.cpp LIBS wmr_replay_core)
wmr_add_gtest(wmr_test_candump_filter LABELS replay SOURCES test_candump_filter.cpp LIBS wmr_canlog)

# The script-driven checks below run the tools directly on the host (python, can-utils, tshark, netns):
# not in a cross build (the GoogleTest suites above run there under the emulator).
if(CMAKE_CROSSCOMPILING)
  return()
endif()

# Third-party readers of our files (can-utils log2long/log2asc, python-can, tshark).
set(WMR_PYTHON3 /usr/bin/python3 CACHE FILEPATH "Python with Debian's python3-can")
foreach(check log2long log2asc pythoncan tshark convert)
  add_test(NAME wmr_replay_thirdparty_${check}
    COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/third_party_check.py ${check}
            --gen $<TARGET_FILE:wmr-canlog-gen> --canlog $<TARGET_FILE:wmr-canlog> --work ${CMAKE_CURRENT_BINARY_DIR}/thirdparty_${check})
  set_tests_properties(wmr_replay_thirdparty_${check} PROPERTIES LABELS replay SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()

# libFuzzer harnesses (fuzz/: clang + libFuzzer, separate from the g++ tree). Built once by the build
# (target wmr_fuzz_clang, an ExternalProject in build/<preset>/fuzz-clang; its own ninja decides what is out
# of date), never inside a test: the tests only run them for WMR_FUZZ_SECONDS, well within their timeout
# on a loaded machine (the old tests rebuilt with clang inside the test and neared their 300 s timeout).
# Not in sanitizer builds (the asan preset runs -L unit only). Without clang++ and libFuzzer the tests skip.
set(WMR_FUZZ_SECONDS 20 CACHE STRING "Fuzzing time of the CTests wmr_canlog_fuzz and wmr_cycle_fuzz")
find_program(WMR_CLANGXX clang++)
string(FIND "${CMAKE_CXX_FLAGS} ${CMAKE_EXE_LINKER_FLAGS}" "-fsanitize" wmr_fuzz_sanitized)
set(wmr_fuzz_dir ${CMAKE_BINARY_DIR}/fuzz-clang)
set(wmr_fuzz_built OFF)
if(WMR_CLANGXX AND wmr_fuzz_sanitized EQUAL -1)
  if(NOT DEFINED CACHE{WMR_CLANG_HAS_LIBFUZZER})
    # Can clang link a libFuzzer harness? (Debian: libclang-rt-dev / the clang package's runtime.)
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer_probe.cpp
         "#include <cstddef>\n#include <cstdint>\n"
         "extern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }\n")
    execute_process(COMMAND ${WMR_CLANGXX} -fsanitize=fuzzer,address,undefined
                            ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer_probe.cpp -o ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer_probe
                    RESULT_VARIABLE wmr_probe_rc OUTPUT_QUIET ERROR_QUIET)
    if(wmr_probe_rc EQUAL 0)
      set(WMR_CLANG_HAS_LIBFUZZER ON CACHE INTERNAL "clang++ links -fsanitize=fuzzer")
    else()
      set(WMR_CLANG_HAS_LIBFUZZER OFF CACHE INTERNAL "clang++ links -fsanitize=fuzzer")
    endif()
  endif()
  if(WMR_CLANG_HAS_LIBFUZZER)
    include(ExternalProject)
    set(wmr_fuzz_args -DCMAKE_CXX_COMPILER=${WMR_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo)
    if(WMR_CCACHE)
      list(APPEND wmr_fuzz_args -DCMAKE_CXX_COMPILER_LAUNCHER=${WMR_CCACHE})
    endif()
    ExternalProject_Add(wmr_fuzz_clang
      SOURCE_DIR ${PROJECT_SOURCE_DIR}/fuzz
      BINARY_DIR ${wmr_fuzz_dir}
      CMAKE_ARGS ${wmr_fuzz_args}
      INSTALL_COMMAND ""
      BUILD_ALWAYS ON
      BUILD_BYPRODUCTS ${wmr_fuzz_dir}/wmr_canlog_fuzz ${wmr_fuzz_dir}/wmr_cycle_fuzz)
    set(wmr_fuzz_built ON)
  endif()
endif()
if(wmr_fuzz_built)
  set(wmr_fuzz_skip "")
else()
  set(wmr_fuzz_skip "not built: no clang++ with libFuzzer, or a sanitizer build")
endif()
# The log parser.
add_test(NAME wmr_canlog_fuzz
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${wmr_fuzz_dir}/wmr_canlog_fuzz ${PROJECT_SOURCE_DIR}/fuzz/corpus
          ${WMR_FUZZ_SECONDS} "${wmr_fuzz_skip}")
set_tests_properties(wmr_canlog_fuzz PROPERTIES LABELS replay SKIP_RETURN_CODE 77 TIMEOUT 300)
# The bus side of the firmware (fuzz/cycle_fuzz.cpp): hal/protocol decoders and FirmwareCycle::process on
# frame sequences; |u| <= 24 V and finite, not driving -> mode off and 0 V.
add_test(NAME wmr_cycle_fuzz
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${wmr_fuzz_dir}/wmr_cycle_fuzz ${PROJECT_SOURCE_DIR}/fuzz/corpus_cycle
          ${WMR_FUZZ_SECONDS} "${wmr_fuzz_skip}")
set_tests_properties(wmr_cycle_fuzz PROPERTIES LABELS "replay;fault" SKIP_RETURN_CODE 77 TIMEOUT 300)

# UDP multicast bus, always in a private network namespace (in_netns.sh: unshare -n, lo up, route
# 224.0.0.0/4 dev lo): a 20,000-frame burst arrives complete and in order; record -> replay -> record round
# trip for wmr-replay and python-can's can.player side by side, timing error reported.
foreach(check burst roundtrip candump)
  add_test(NAME wmr_replay_udp_${check}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/udp_netns_check.py
            ${check} --gen $<TARGET_FILE:wmr-canlog-gen> --record $<TARGET_FILE:wmr-record>
            --replay $<TARGET_FILE:wmr-replay> --python ${WMR_PYTHON3} --work ${CMAKE_CURRENT_BINARY_DIR}/udp_${check})
  set_tests_properties(wmr_replay_udp_${check} PROPERTIES LABELS replay SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL ON)
endforeach()

# Regression replay through the firmware: a recorded lockstep Scenario 1 run is identical through
# wmr-replay --through-firmware; a changed gain or an altered recorded command is the first divergence.
if(TARGET wmr-firmware AND TARGET wmr-emulator)
  add_test(NAME wmr_replay_through_firmware
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/udp_netns_check.py
            firmware --gen $<TARGET_FILE:wmr-canlog-gen> --record $<TARGET_FILE:wmr-record>
            --replay $<TARGET_FILE:wmr-replay> --firmware $<TARGET_FILE:wmr-firmware>
            --emulator $<TARGET_FILE:wmr-emulator> --work ${CMAKE_CURRENT_BINARY_DIR}/udp_firmware)
  set_tests_properties(wmr_replay_through_firmware PROPERTIES LABELS replay SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL ON)
endif()

# issue 12: a recorded lockstep cia402 Scenario 1 run (NMT/SDO start-up, RPDO1/TPDO1 cycles, shut-down) is
# identical through wmr-replay --through-firmware; a changed gain, an altered RPDO1, an altered SDO response,
# other node ids and an altered NMT stop are each the first divergence (labels replay;drivers).
if(TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-record AND TARGET wmr-replay)
  add_test(NAME wmr_replay_cia402
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cia402_replay_check.py
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cia402_replay)
  set_tests_properties(wmr_replay_cia402 PROPERTIES LABELS "replay;drivers" SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL ON)
  add_test(NAME wmr_replay_cia402_realtime
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cia402_replay_check.py
            --realtime --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cia402_replay_realtime)
  set_tests_properties(wmr_replay_cia402_realtime PROPERTIES LABELS "replay;drivers" SKIP_RETURN_CODE 77 TIMEOUT 300
                       RUN_SERIAL ON)
endif()

# Command-line behaviour: line-numbered errors, --lenient, actuation withheld from socketcan: (dry run).
add_test(NAME wmr_replay_cli
  COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli_check.py --record $<TARGET_FILE:wmr-record>
          --replay $<TARGET_FILE:wmr-replay> --work ${CMAKE_CURRENT_BINARY_DIR}/cli)
set_tests_properties(wmr_replay_cli PROPERTIES LABELS replay TIMEOUT 120)

# pcap input as tshark/dumpcap and others write it: pcapng (made by editcap), host byte order ids.
add_test(NAME wmr_canlog_pcap_formats
  COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/pcap_formats_check.py --canlog $<TARGET_FILE:wmr-canlog>
          --replay $<TARGET_FILE:wmr-replay> --work ${CMAKE_CURRENT_BINARY_DIR}/pcap_formats)
set_tests_properties(wmr_canlog_pcap_formats PROPERTIES LABELS replay SKIP_RETURN_CODE 77 TIMEOUT 120)

# The UDP bus's open error names the failing call (IP_ADD_MEMBERSHIP or connect()), in a private netns.
add_test(NAME wmr_udp_open_error
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/udp_open_error_check.py
          --record $<TARGET_FILE:wmr-record> --work ${CMAKE_CURRENT_BINARY_DIR}/udp_open_error)
set_tests_properties(wmr_udp_open_error PROPERTIES LABELS "replay;fault" SKIP_RETURN_CODE 77 TIMEOUT 120)

# Two outputs of one program on one file (path, symbolic or hard link, two spellings): refused, exit 2.
if(TARGET wmr-firmware AND TARGET wmr-emulator)
  add_test(NAME wmr_same_file_outputs
    COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/outputs_check.py --record $<TARGET_FILE:wmr-record>
            --canlog $<TARGET_FILE:wmr-canlog> --firmware $<TARGET_FILE:wmr-firmware>
            --emulator $<TARGET_FILE:wmr-emulator> --work ${CMAKE_CURRENT_BINARY_DIR}/same_file)
  set_tests_properties(wmr_same_file_outputs PROPERTIES LABELS "replay;fault" TIMEOUT 120)
endif()

# Fault tests (issue 10): full disk, a bad second output, a log truncated while replayed, plain candump
# input, --loop 0 pacing, the lockstep EStop cycle assignment of --through-firmware.
foreach(case pcap truncate plain loop fulldisk estop)
  set(_cmd ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/fault_check.py ${case} --record $<TARGET_FILE:wmr-record>
           --replay $<TARGET_FILE:wmr-replay> --gen $<TARGET_FILE:wmr-canlog-gen> --work ${CMAKE_CURRENT_BINARY_DIR}/fault_${case})
  if(case STREQUAL "estop")
    if(NOT (TARGET wmr-firmware AND TARGET wmr-emulator))
      continue()
    endif()
    list(APPEND _cmd --firmware $<TARGET_FILE:wmr-firmware> --emulator $<TARGET_FILE:wmr-emulator>)
  endif()
  if(case STREQUAL "fulldisk" OR case STREQUAL "estop")
    add_test(NAME wmr_fault_${case} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${_cmd})
    set_tests_properties(wmr_fault_${case} PROPERTIES RUN_SERIAL ON)
  else()
    add_test(NAME wmr_fault_${case} COMMAND ${_cmd})
  endif()
  set_tests_properties(wmr_fault_${case} PROPERTIES LABELS "replay;fault" SKIP_RETURN_CODE 77 TIMEOUT 180)
endforeach()
