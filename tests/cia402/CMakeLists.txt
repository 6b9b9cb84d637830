# issue 12, cia402 profile (label drivers): the emulated CiA 402 drive, the firmware's CANopen master against
# it, the EDS against the emulator's dictionary, tshark's CANopen dissector on a recorded run, HIL.
if(TARGET wmr_sim_drivers)
  wmr_add_gtest(cia402_drive_test LABELS "unit;drivers" SOURCES cia402_drive_test.cpp LIBS wmr_sim_drivers wmr_sim)
  add_executable(cia402_od_dump od_dump.cpp)
  target_link_libraries(cia402_od_dump PRIVATE wmr_sim_drivers)
  wmr_host_target(cia402_od_dump)
  # The EDS (CiA 306) lists exactly the objects of the emulated drive's dictionary (two node ids: $NODEID).
  foreach(node 1 2)
    add_test(NAME cia402_eds_matches_dictionary_node${node}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/eds_check.py ${PROJECT_SOURCE_DIR}/hal/protocol/cia402_drive.eds
              ${node} $<TARGET_FILE:cia402_od_dump> ${node})
    set_tests_properties(cia402_eds_matches_dictionary_node${node} PROPERTIES LABELS "unit;drivers")
  endforeach()
endif()
if(TARGET wmr_sim_drivers AND TARGET wmr_drivers)
  wmr_add_gtest(cia402_profile_test LABELS "unit;drivers;fault" SOURCES cia402_profile_test.cpp
                LIBS wmr_drivers wmr_sim_drivers)
endif()
