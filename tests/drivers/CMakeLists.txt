# Driver profiles (issue 12): label drivers (+ fault for the loss / clamp cases).
if(TARGET wmr_sim_node)
  wmr_add_gtest(vesc_profile_test LABELS drivers SOURCES vesc_profile_test.cpp LIBS wmr_sim_node)
  add_test(NAME fault.vesc_profile COMMAND vesc_profile_test --gtest_filter=VescProfileFault.*)
  set_tests_properties(fault.vesc_profile PROPERTIES LABELS "drivers;fault")
endif()
# vesc.dbc: canmatrix (python3-canmatrix, /usr/bin/python3) decodes the frames our code produced.
if(TARGET wmr_sim_node)
  add_executable(vesc_frames_dump vesc_frames_dump.cpp)
  target_link_libraries(vesc_frames_dump PRIVATE wmr_sim_node)
  wmr_host_target(vesc_frames_dump)
  add_test(NAME drivers.vesc_dbc_canmatrix
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/vesc_dbc_check.py ${PROJECT_SOURCE_DIR}/hal/protocol/vesc.dbc
            $<TARGET_FILE:vesc_frames_dump>)
  set_tests_properties(drivers.vesc_dbc_canmatrix PROPERTIES LABELS drivers)
endif()
# [drivers] keys of the robot configuration (firmware/config).
if(TARGET wmr_config)
  wmr_add_gtest(drivers_config_test LABELS drivers SOURCES drivers_config_test.cpp LIBS wmr_config)
endif()
# Real time (issue 12): wmr-emulator and wmr-firmware --mode realtime with the vesc / cia402 profile over the UDP
# bus in a private network namespace, recorded by wmr-record: the start-up completes, commands flow, and every
# way out (end of run; SIGTERM mid-run: label fault) leaves the motors off. No timing or tracking criterion.
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-record)
  foreach(profile vesc cia402)
    foreach(case run sigterm)
      set(_name drivers_realtime_${profile})
      set(_labels "hil;drivers")
      if(case STREQUAL "sigterm")
        set(_name ${_name}_sigterm)
        set(_labels "hil;drivers;fault")
      endif()
      add_test(NAME ${_name}
        COMMAND sh ${PROJECT_SOURCE_DIR}/tests/replay/in_netns.sh /usr/bin/python3
                ${CMAKE_CURRENT_SOURCE_DIR}/realtime_drivers_check.py ${profile} ${case}
                --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/realtime/${profile}_${case})
      # Real-time runs must not compete with each other for the CPU.
      set_tests_properties(${_name} PROPERTIES LABELS "${_labels}" SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL ON)
    endforeach()
  endforeach()
endif()
# Every profile at 20, 50, 100, 200 and 500 Hz in lockstep through scripts/run-main.sh --config with the profile
# and the rate set in the file: RUN, never FAULT, the wmr-sim comparison for the
# profile in effect. About 5 runs of 3 s of Scenario 1 per profile.
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-sim)
  foreach(profile native vesc cia402)
    add_test(NAME drivers_rates_${profile}
      COMMAND sh ${PROJECT_SOURCE_DIR}/tests/replay/in_netns.sh /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/rates_check.py
              ${profile} --root ${PROJECT_SOURCE_DIR} --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/rates/${profile})
    set_tests_properties(drivers_rates_${profile} PROPERTIES LABELS "drivers;interop;hil" SKIP_RETURN_CODE 77 TIMEOUT 300)
  endforeach()
endif()
# vesc.dbc pinned to the VESC firmware's constants (vedderb/bldc comm/comm_can.c, datatypes.h; cited in the
# script): ids, byte order, sizes, signedness, scales, decoded by canmatrix.
add_test(NAME drivers.vesc_dbc_pinned_to_vesc_firmware
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/vesc_scales_check.py ${PROJECT_SOURCE_DIR}/hal/protocol/vesc.dbc)
set_tests_properties(drivers.vesc_dbc_pinned_to_vesc_firmware PROPERTIES LABELS "drivers;interop")
# The driver seam: the concept DriverProfile per profile (static_asserts), classify() per profile and against
# take() / emit() / shutdown(), DriverSet holding only the configured profile.
if(TARGET wmr_drivers AND TARGET wmr_sim_drivers)
  wmr_add_gtest(driver_profile_test LABELS "unit;drivers" SOURCES driver_profile_test.cpp
                LIBS wmr_drivers wmr_sim_drivers)
endif()
# wmr-sim's in-process pair (sim/node/inprocess_pair.hpp) exits as wmr-firmware does: a VESC run whose
# battery is below the undervoltage limit (24 V < 25 V) ends in a latched driver fault, exit status 4.
if(TARGET wmr-sim)
  add_test(NAME drivers.sim_pair_latched_fault_exit_4
    COMMAND sh -c "\"$0\" --driver-profile vesc --set vesc_min_input_V=25 --tf 1 --out \"$1\" --quiet; test $? -eq 4"
            $<TARGET_FILE:wmr-sim> ${CMAKE_CURRENT_BINARY_DIR}/sim_pair_exit_4)
  set_tests_properties(drivers.sim_pair_latched_fault_exit_4 PROPERTIES LABELS drivers TIMEOUT 60)
endif()
