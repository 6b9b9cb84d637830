# Bad command-line input to every host program (issue 10): a table of cases per program, each must exit 2
# with one stderr line naming the option (and its range), no signal, nothing created or overwritten.
if(TARGET wmr_sim_node)
  # One CTest for the whole binary (gtest_discover_tests flattens a label list).
  add_executable(wmr_test_crash_logs crash_logs_test.cpp)
  wmr_host_target(wmr_test_crash_logs)
  target_link_libraries(wmr_test_crash_logs PRIVATE wmr_sim_node GTest::gtest GTest::gtest_main)
  add_test(NAME wmr_test_crash_logs COMMAND wmr_test_crash_logs)
  set_tests_properties(wmr_test_crash_logs PROPERTIES LABELS "unit;fault" TIMEOUT 60)
endif()
# The command-line layer (firmware/config/options.hpp) on its own.
if(TARGET wmr_config)
  add_executable(wmr_test_options options_test.cpp)
  target_link_libraries(wmr_test_options PRIVATE wmr_config GTest::gtest GTest::gtest_main)
  add_test(NAME wmr_test_options COMMAND wmr_test_options)
  set_tests_properties(wmr_test_options PROPERTIES LABELS "cli;unit" TIMEOUT 60)
endif()
if(CMAKE_CROSSCOMPILING)
  return()
endif()
set(WMR_PYTHON3 /usr/bin/python3 CACHE FILEPATH "Python with Debian's python3-can")
foreach(prog wmr-sim wmr-emulator wmr-hil-log wmr-record wmr-replay wmr-canlog-gen wmr-canlog-bench wmr-canlog)
  if(TARGET ${prog})
    add_test(NAME wmr_cli_table_${prog}
      COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli_table_check.py ${prog} --bin $<TARGET_FILE:${prog}>
              --work ${CMAKE_CURRENT_BINARY_DIR}/${prog})
    set_tests_properties(wmr_cli_table_${prog} PROPERTIES LABELS "unit;fault" TIMEOUT 300)
  endif()
endforeach()
# --help of every program that takes a bus string lists python-can's aliases too (issue 14).
if(TARGET wmr-record AND TARGET wmr-replay AND TARGET wmr-emulator AND TARGET wmr-firmware)
  add_test(NAME wmr_cli_bus_spec_help
    COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/bus_spec_help_check.py $<TARGET_FILE:wmr-record>
            $<TARGET_FILE:wmr-replay> $<TARGET_FILE:wmr-emulator> $<TARGET_FILE:wmr-firmware>)
  set_tests_properties(wmr_cli_bus_spec_help PROPERTIES LABELS unit TIMEOUT 60)
endif()

# --version of every program (hal/util/version.hpp): "PROGRAM VERSION (git DESCRIBE, BUILD TYPE, TARGET,
# COMPILER)" on stdout, exit 0, whatever else is on the command line.
foreach(prog wmr-firmware wmr-emulator wmr-sim wmr-hil-log wmr-campaign wmr-record wmr-replay wmr-canlog
             wmr-canlog-gen wmr-canlog-bench)
  if(TARGET ${prog})
    add_test(NAME wmr_version_${prog} COMMAND $<TARGET_FILE:${prog}> --bogus-option --version)
    set_tests_properties(wmr_version_${prog} PROPERTIES LABELS unit TIMEOUT 30
      PASS_REGULAR_EXPRESSION "^${prog} [0-9]+\\.[0-9]+\\.[0-9]+ \\(git [^,]+, ${CMAKE_BUILD_TYPE}, ${CMAKE_SYSTEM_PROCESSOR}-${CMAKE_SYSTEM_NAME}[^,]*, ${CMAKE_CXX_COMPILER_ID} [0-9.]+\\)\n$")
  endif()
endforeach()

# The key flags of every program that reads a robot configuration against the key table: names, ranges,
# one definition, a flag overrides only its key (--driver-profile vesc keeps the file's VESC ids), hex
# ids, one message per error kind (firmware/config/options.hpp).
set(_wmr_key_flag_programs "")
foreach(prog wmr-firmware wmr-emulator wmr-sim wmr-replay)
  if(TARGET ${prog})
    list(APPEND _wmr_key_flag_programs "${prog}=$<TARGET_FILE:${prog}>")
  endif()
endforeach()
if(TARGET wmr-firmware)
  add_test(NAME cli_key_flags
    COMMAND ${WMR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/key_flags_check.py --work ${CMAKE_CURRENT_BINARY_DIR}/key_flags
            ${_wmr_key_flag_programs})
  set_tests_properties(cli_key_flags PROPERTIES LABELS "cli;unit" TIMEOUT 60)
endif()
