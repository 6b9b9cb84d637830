# A third node on the bus: replay, forgery, reset replay, noise on the E2E streams, VESC spoofs. Each test
# is one attack against the firmware cycle or the emulator's drivers, deterministic (no timing in pass/fail),
# each a few milliseconds. Labels fault;security.
if(TARGET wmr_sim_node AND TARGET wmr_runtime)
  wmr_add_gtest(security_attack_test LABELS fault security
                SOURCES native_attack_test.cpp vesc_attack_test.cpp secoc_test.cpp
                LIBS wmr_sim_node wmr_runtime wmr_hal_can)
endif()

# [security] auth = cmac in lockstep: logs identical with and without the MAC, every MAC verified, a
# group-readable key refused (firmware + emulator over the UDP bus in a private network namespace, ~3 s).
find_program(WMR_SECURITY_UNSHARE unshare)
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND WMR_SECURITY_UNSHARE)
  add_test(NAME security_auth_lockstep
    COMMAND ${WMR_SECURITY_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/auth_lockstep_check.py
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/auth_lockstep)
  set_tests_properties(security_auth_lockstep PROPERTIES LABELS "hil;security" TIMEOUT 300)
endif()

# wmr-replay --through-firmware of a run recorded with auth = cmac: the CommandMac frames reproduced with
# the key file, or NOT REPRODUCIBLE / the divergence that names the key (~10 s, private network namespace).
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-record AND TARGET wmr-replay)
  add_test(NAME security_auth_replay
    COMMAND sh ${PROJECT_SOURCE_DIR}/tests/replay/in_netns.sh /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/auth_replay_check.py
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/auth_replay)
  set_tests_properties(security_auth_replay PROPERTIES LABELS "replay;security" SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL ON)
endif()
