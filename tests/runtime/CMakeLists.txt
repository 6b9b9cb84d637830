# Runtime layer tests: the safety supervisor, the firmware cycle, and firmware + emulator over a bus.
if(TARGET wmr_supervisor)
  wmr_add_gtest(supervisor_test LABELS unit SOURCES supervisor_test.cpp LIBS wmr_supervisor)
endif()
if(TARGET wmr_runtime)
  wmr_add_gtest(firmware_cycle_test LABELS unit SOURCES firmware_cycle_test.cpp LIBS wmr_runtime)
endif()
