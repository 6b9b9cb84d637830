# Runtime layer tests: the safety supervisor, the firmware cycle, and firmware + emulator over a bus.
if(TARGET wmr_supervisor)
  wmr_add_gtest(supervisor_test LABELS unit SOURCES supervisor_test.cpp LIBS wmr_supervisor)
endif()
if(TARGET wmr_runtime)
  wmr_add_gtest(firmware_cycle_test LABELS unit SOURCES firmware_cycle_test.cpp LIBS wmr_runtime)
  wmr_add_gtest(firmware_cycle_fault_test LABELS unit SOURCES firmware_cycle_fault_test.cpp LIBS wmr_runtime)
  # Label fault: each fault binary (or filter) as one test (gtest_discover_tests of CMake 3.25 drops a
  # second label).
  add_test(NAME fault.firmware_cycle COMMAND firmware_cycle_fault_test)
  set_tests_properties(fault.firmware_cycle PROPERTIES LABELS fault)
  wmr_add_gtest(timing_stats_test LABELS unit SOURCES timing_stats_test.cpp LIBS wmr_runtime)
  # Counts allocations with tests/support's replacement allocator (absent under sanitizers).
  if(TARGET wmr_test_alloc_counter)
    wmr_add_gtest(cycle_no_heap_test LABELS unit SOURCES cycle_no_heap_test.cpp
                  LIBS wmr_runtime wmr_hal_can wmr_test_alloc_counter)
  endif()
  # The runtime and supervisor libraries need no heap and no exception machinery (undefined symbols).
  if(EXISTS ${PROJECT_SOURCE_DIR}/tests/control/check_no_heap_symbols.sh)
    add_test(NAME runtime_no_heap_no_exceptions
      COMMAND bash ${PROJECT_SOURCE_DIR}/tests/control/check_no_heap_symbols.sh ${CMAKE_NM}
              $<TARGET_FILE:wmr_runtime> $<TARGET_FILE:wmr_supervisor> $<TARGET_FILE:wmr_drivers>)
    set_tests_properties(runtime_no_heap_no_exceptions PROPERTIES LABELS unit)
  endif()
endif()
if(TARGET wmr_sim_node)
  wmr_add_gtest(runtime_loop_test LABELS unit SOURCES runtime_loop_test.cpp LIBS wmr_sim_node wmr_hal_can)
  wmr_add_gtest(emulator_node_test LABELS unit SOURCES emulator_node_test.cpp LIBS wmr_sim_node wmr_hal_can)
  wmr_add_gtest(fingerprint_watch_test LABELS unit fault SOURCES fingerprint_watch_test.cpp LIBS wmr_sim_node)
  # The drivers' fault tests (E2E rejection, junk flood, late commands, spoofs, applied offset): label fault.
  add_test(NAME fault.emulator_node COMMAND emulator_node_test --gtest_filter=EmulatorNodeFault.*)
  set_tests_properties(fault.emulator_node PROPERTIES LABELS fault)
  wmr_add_gtest(scenario_config_test LABELS unit SOURCES scenario_config_test.cpp LIBS wmr_runtime wmr_sim)
  # Issue 10: data age, pose plausibility, plant lost, final mode-off, receive ring, log flushing.
  # One CTest for the whole executable: wmr_add_gtest's discovery takes a single label only.
  add_executable(fault_runtime_test fault_runtime_test.cpp)
  wmr_host_target(fault_runtime_test)
  target_link_libraries(fault_runtime_test PRIVATE wmr_sim_node wmr_hal_can GTest::gtest GTest::gtest_main)
  add_test(NAME runtime_fault_gtests COMMAND fault_runtime_test)
  set_tests_properties(runtime_fault_gtests PROPERTIES LABELS "unit;fault" TIMEOUT 120)
endif()

# wmr-firmware's options (issue 10): a table of bad values, each exit 2 with one line naming the option
# and its range, never a signal.
if(TARGET wmr-firmware)
  wmr_target_runner(wmr-firmware fw_runner)
  add_test(NAME runtime_firmware_cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/firmware_cli_check.py ${fw_runner})
  set_tests_properties(runtime_firmware_cli PROPERTIES LABELS "unit;fault" TIMEOUT 120)
endif()

# HIL (label hil): wmr-firmware and wmr-emulator as two processes over the UDP bus, inside a private
# network namespace (unshare -n; hil_check.py refuses to run anywhere else).
find_program(WMR_UNSHARE unshare)
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-sim
   AND WMR_UNSHARE)
  foreach(case lockstep-s1 realtime-10s realtime-pose-loss pose-loss estop driver-fault)
    add_test(NAME runtime_hil_${case}
      COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_check.py ${case}
              --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/${case})
    set_tests_properties(runtime_hil_${case} PROPERTIES LABELS hil TIMEOUT 300)
  endforeach()
  # Issue 10: kill -9 / SIGSTOP / SIGINT of either process, a flood (labels hil;fault).
  if(TARGET wmr-record)
    set(fault_cases lockstep-emulator-kill lockstep-emulator-stop lockstep-sigint realtime-sigint
        realtime-firmware-kill realtime-firmware-stop realtime-flood realtime-emulator-kill realtime-emulator-stop
        lockstep-firmware-kill lockstep-firmware-stop lockstep-signals closed-stdout fingerprint)
    if(TARGET wmr-replay)
      list(APPEND fault_cases realtime-missed-replay)
    endif()
    foreach(case ${fault_cases})
      add_test(NAME runtime_fault_${case}
        COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/fault_check.py ${case}
                --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/fault/${case})
      set_tests_properties(runtime_fault_${case} PROPERTIES LABELS "hil;fault" TIMEOUT 300)
    endforeach()
    # Real-time cases must not compete with each other (or with the real-time HIL runs) for the CPU.
    set_tests_properties(runtime_fault_realtime-sigint runtime_fault_realtime-firmware-kill
                         runtime_fault_realtime-firmware-stop runtime_fault_realtime-flood
                         runtime_fault_realtime-emulator-kill runtime_fault_realtime-emulator-stop
                         PROPERTIES RUN_SERIAL TRUE)
    if(TARGET wmr-replay)
      set_tests_properties(runtime_fault_realtime-missed-replay PROPERTIES LABELS "hil;fault;replay" RUN_SERIAL TRUE)
    endif()
  endif()
  # Fault cases (label fault): a hostile node on the bus, a driver that applies something else.
  foreach(case junk-flood applied-mismatch)
    add_test(NAME runtime_hil_${case}
      COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_check.py ${case}
              --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/${case})
    set_tests_properties(runtime_hil_${case} PROPERTIES LABELS "hil;fault" TIMEOUT 300)
  endforeach()
  set_tests_properties(runtime_hil_junk-flood PROPERTIES RUN_SERIAL TRUE)
  # Issue 14: an EStop from python-can with its default is_extended_id=True is ignored and counted.
  add_test(NAME runtime_hil_extended-estop
    COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_check.py extended-estop
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/extended-estop)
  set_tests_properties(runtime_hil_extended-estop PROPERTIES LABELS "hil;fault" TIMEOUT 300 RUN_SERIAL TRUE)
  # Issue 12: lockstep Scenario 1 with the vesc driver profile and a sagging battery (labels hil;drivers).
  add_test(NAME runtime_hil_lockstep-s1-vesc
    COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_check.py lockstep-s1-vesc
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/lockstep-s1-vesc)
  set_tests_properties(runtime_hil_lockstep-s1-vesc PROPERTIES LABELS "hil;drivers" TIMEOUT 300)
  # ... recorded (wmr-record) and reproduced by wmr-replay --through-firmware --driver-profile vesc.
  if(TARGET wmr-record AND TARGET wmr-replay)
    add_test(NAME runtime_hil_vesc-replay
      COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_check.py vesc-replay
              --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/vesc-replay)
    set_tests_properties(runtime_hil_vesc-replay PROPERTIES LABELS "replay;drivers" TIMEOUT 300)
  endif()
  # The two real-time runs must not compete with each other for the CPU.
  set_tests_properties(runtime_hil_realtime-10s runtime_hil_realtime-pose-loss PROPERTIES RUN_SERIAL TRUE)
endif()

# Issue 11 item 6: the example non-paper robot (configs/examples/small_indoor.ini) following its waypoint
# route, firmware + emulator over the UDP bus in lockstep (labels config;hil).
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-sim
   AND WMR_UNSHARE)
  add_test(NAME runtime_hil_config_small_indoor
    COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/config_hil_check.py
            ${PROJECT_SOURCE_DIR}/configs/examples/small_indoor.ini
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/config_small_indoor)
  set_tests_properties(runtime_hil_config_small_indoor PROPERTIES LABELS "config;hil" TIMEOUT 300)
endif()
