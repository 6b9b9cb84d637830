# A third node on the bus: replay, forgery, reset replay, noise on the E2E streams, VESC spoofs. Each test
# is one attack against the firmware cycle or the emulator's drivers, deterministic (no timing in pass/fail),
# each a few milliseconds. Labels fault;security.
if(TARGET wmr_sim_node AND TARGET wmr_runtime)
  wmr_add_gtest(security_attack_test LABELS fault security
                SOURCES native_attack_test.cpp vesc_attack_test.cpp
                LIBS wmr_sim_node wmr_runtime wmr_hal_can)
endif()
