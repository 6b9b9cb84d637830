# issue 12, cia402 profile (label drivers): the emulated CiA 402 drive, the firmware's CANopen master against
# it, the EDS against the emulator's dictionary, tshark's CANopen dissector on a recorded run, HIL.
if(TARGET wmr_sim_drivers)
  wmr_add_gtest(cia402_drive_test LABELS "unit;drivers" SOURCES cia402_drive_test.cpp LIBS wmr_sim_drivers wmr_sim)
  add_executable(cia402_od_dump od_dump.cpp)
  target_link_libraries(cia402_od_dump PRIVATE wmr_sim_drivers)
  wmr_host_target(cia402_od_dump)
  # The EDS (CiA 306) lists exactly the objects of the emulated drive's dictionary (two node ids: $NODEID).
  # A host check (the script runs the dump directly): not in the cross build.
  foreach(node 1 2)
    if(CMAKE_CROSSCOMPILING)
      break()
    endif()
    add_test(NAME cia402_eds_matches_dictionary_node${node}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/eds_check.py ${PROJECT_SOURCE_DIR}/hal/protocol/cia402_drive.eds
              ${node} $<TARGET_FILE:cia402_od_dump> ${node})
    set_tests_properties(cia402_eds_matches_dictionary_node${node} PROPERTIES LABELS "unit;drivers")
  endforeach()
  # The EDS in a strict CiA 306 reader ($NODEID only with an offset, 0x1005/0x1014/0x1019 present), and the
  # reader refuses corrupted copies (it can fail).
  if(NOT CMAKE_CROSSCOMPILING)
    add_test(NAME cia402_eds_strict_cia306
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/eds_strict.py ${PROJECT_SOURCE_DIR}/hal/protocol/cia402_drive.eds)
    add_test(NAME cia402_eds_strict_refuses_corruptions
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/eds_strict.py ${PROJECT_SOURCE_DIR}/hal/protocol/cia402_drive.eds
              --self-test)
    set_tests_properties(cia402_eds_strict_cia306 cia402_eds_strict_refuses_corruptions
                         PROPERTIES LABELS "unit;drivers;interop")
  endif()
endif()
if(TARGET wmr_sim_drivers AND TARGET wmr_drivers)
  wmr_add_gtest(cia402_profile_test LABELS "unit;drivers;fault" SOURCES cia402_profile_test.cpp
                LIBS wmr_drivers wmr_sim_drivers)
  # Stock drives at their defaults, late answers, every rate, the id plan, the SDO client, the walk.
  wmr_add_gtest(cia402_interop_test LABELS "unit;drivers;interop" SOURCES cia402_interop_test.cpp
                LIBS wmr_drivers wmr_sim_drivers)
  # The CiA 301 services (NMT master, heartbeat, EMCY consumer) as their own units.
  wmr_add_gtest(cia402_services_test LABELS "unit;drivers;cia402" SOURCES cia402_services_test.cpp
                LIBS wmr_drivers)
endif()
# Two processes over the UDP bus in a private network namespace (tests/replay/in_netns.sh): Scenario 1
# converges, every fault path end to end, tshark's CANopen dissector on a recorded run.
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-record)
  foreach(case s1 emcy sdo-abort never-boot fault-start heartbeat quick-stop tshark late)
    add_test(NAME cia402_hil_${case}
      COMMAND sh ${PROJECT_SOURCE_DIR}/tests/replay/in_netns.sh /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cia402_hil_check.py
              ${case} --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/${case})
    if(case STREQUAL "late")
      set_tests_properties(cia402_hil_${case} PROPERTIES LABELS "drivers;hil;interop" SKIP_RETURN_CODE 77 TIMEOUT 300)
    elseif(case STREQUAL "s1" OR case STREQUAL "tshark" OR case STREQUAL "fault-start")
      set_tests_properties(cia402_hil_${case} PROPERTIES LABELS "drivers;hil" SKIP_RETURN_CODE 77 TIMEOUT 300)
    else()
      set_tests_properties(cia402_hil_${case} PROPERTIES LABELS "drivers;hil;fault" SKIP_RETURN_CODE 77 TIMEOUT 300)
    endif()
  endforeach()
  # The EDS against wmr-emulator --dump-od itself (the program a user would ask).
  add_test(NAME cia402_eds_matches_wmr_emulator
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/eds_check.py ${PROJECT_SOURCE_DIR}/hal/protocol/cia402_drive.eds
            5 $<TARGET_FILE:wmr-emulator> --driver-profile cia402 --right-node-id 5 --left-node-id 6 --dump-od)
  set_tests_properties(cia402_eds_matches_wmr_emulator PROPERTIES LABELS "unit;drivers")
endif()
