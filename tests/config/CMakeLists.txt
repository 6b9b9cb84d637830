# The robot configuration (issue 11): label config (bad input also fault).
if(TARGET wmr_config)
  wmr_add_gtest(config_test LABELS config SOURCES config_test.cpp LIBS wmr_config wmr_runtime)
  target_compile_definitions(config_test PRIVATE WMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME fault.config_bad_input COMMAND config_test --gtest_filter=BadConfig.*)
  set_tests_properties(fault.config_bad_input PROPERTIES LABELS "config;fault")
endif()

# The four programs on the command line: bad files (config;fault) and agreement on the shipped files.
if(TARGET wmr-firmware AND TARGET wmr-sim AND TARGET wmr-emulator AND TARGET wmr-replay AND NOT CMAKE_CROSSCOMPILING)
  foreach(case bad-files agree)
    add_test(NAME config_cli_${case}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/config_cli_check.py ${case}
              --bin-dir ${CMAKE_BINARY_DIR} --src ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli/${case})
    set_tests_properties(config_cli_${case} PROPERTIES LABELS config TIMEOUT 300)
  endforeach()
  set_tests_properties(config_cli_bad-files PROPERTIES LABELS "config;fault")
  # Input files that are not regular files (a FIFO, a device) and waypoint files with a tiny step, a NUL
  # byte or a BOM: exit 2 with the path (and FILE:LINE), never a hang (label fault).
  foreach(case fifo waypoints)
    add_test(NAME config_file_kind_${case}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/file_kind_check.py ${case}
              --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/file_kind/${case})
    set_tests_properties(config_file_kind_${case} PROPERTIES LABELS "config;fault" TIMEOUT 300)
  endforeach()
  # Runs through the configuration: in-process (wmr-sim) and lockstep HIL (two processes over the UDP bus in
  # a private network namespace, as tests/runtime/hil_check.py).
  foreach(case files-sim rates-sim)
    add_test(NAME config_run_${case}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/config_run_check.py ${case}
              --bin-dir ${CMAKE_BINARY_DIR} --src ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/run/${case})
    set_tests_properties(config_run_${case} PROPERTIES LABELS config TIMEOUT 300)
  endforeach()
  find_program(WMR_UNSHARE unshare)
  if(WMR_UNSHARE AND TARGET wmr-hil-log)
    foreach(case files-lockstep rates-lockstep mismatch)
      add_test(NAME config_run_${case}
        COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/config_run_check.py ${case}
                --bin-dir ${CMAKE_BINARY_DIR} --src ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/run/${case})
      set_tests_properties(config_run_${case} PROPERTIES LABELS "config;hil" TIMEOUT 300)
    endforeach()
  endif()
endif()
