# issue 12, cia402 profile (label drivers): the emulated CiA 402 drive, the firmware's CANopen master against
# it, the EDS against the emulator's dictionary, tshark's CANopen dissector on a recorded run, HIL.
if(TARGET wmr_sim_drivers)
  wmr_add_gtest(cia402_drive_test LABELS "unit;drivers" SOURCES cia402_drive_test.cpp LIBS wmr_sim_drivers wmr_sim)
endif()
