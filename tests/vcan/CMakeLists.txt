# vcan: SocketCAN on real vcan interfaces, inside a user-mode Linux guest (tools/vcan-vm/), or natively
# where the host has vcan0. Label vcan. How to add a test: see WmrVcanTest.cmake (wmr_add_vcan_test).
option(WMR_VCAN_TESTS "Register the vcan tests (user-mode Linux guest, or the host's vcan0)" ON)
if(NOT WMR_VCAN_TESTS)
  message(STATUS "vcan: WMR_VCAN_TESTS=OFF: no vcan tests registered")
  return()
endif()
if(CMAKE_CROSSCOMPILING)
  message(STATUS "vcan: cross build, the x86_64 user-mode Linux guest cannot run its binaries: tests/vcan skipped")
  return()
endif()
# AddressSanitizer reserves more address space than a user-mode Linux process has (it aborts at start
# in the guest), and sanitizer runtimes cannot be linked statically: the asan preset has no vcan tests.
string(FIND "${CMAKE_CXX_FLAGS} ${CMAKE_EXE_LINKER_FLAGS}" "-fsanitize" wmr_vcan_sanitized)
if(NOT wmr_vcan_sanitized EQUAL -1)
  message(STATUS "vcan: sanitizer build, binaries cannot run in the user-mode Linux guest: tests/vcan skipped")
  return()
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/WmrVcanTest.cmake)

add_executable(wmr_vcan_smoke vcan_smoke.cpp)
wmr_host_target(wmr_vcan_smoke)
wmr_vcan_static(wmr_vcan_smoke)

# Raw sockets on vcan0: frames in order, kernel filter, vcan1 separate from vcan0.
wmr_add_vcan_test(NAME smoke COMMAND wmr_vcan_smoke vcan0 vcan1 TIMEOUT 60)

# Two processes over vcan0 in lockstep (ping/echo): the template for firmware + emulator tests.
wmr_add_vcan_test(NAME two_process COMMAND two_process.sh $<TARGET_FILE:wmr_vcan_smoke> 2000 TIMEOUT 60)

# The SocketCAN backend's own GoogleTest suite (tests/hal), on a real vcan0 in the guest.
if(TARGET wmr_test_socketcan_vcan)
  wmr_add_vcan_test(NAME socketcan_vcan COMMAND wmr_test_socketcan_vcan TIMEOUT 120)
endif()

# Firmware + emulator as two processes over socketcan:vcan0 in the guest, checked by the same script as
# the UDP hil tests (tests/runtime/hil_check.py, run by the host's /usr/bin/python3 through hostfs):
#   lockstep_s1              Scenario 1, its first 40 s (the UDP runtime_hil_lockstep-s1 runs all 140 s), in
#                            lockstep; hil log.csv (and metrics.json) equal `wmr-sim --wire-quantisation`
#                            (run in the guest) byte for byte; prints the two-process lockstep wall time
#                            inside the guest.
#   supervisor_pose_loss     pose frames stop at 60 s, resume at 62 s: both commands 0 V within 3 cycles,
#                            driving again at the first fresh pose, tracking resumes.
#   supervisor_estop         EStop at 50 s, reset at 60 s: 0 V throughout, driving after the reset.
#   supervisor_driver_fault  left driver overcurrent bit over [50 s, 51 s): 0 V in every faulty cycle.
#   lockstep_s1_vesc         Scenario 1 with the vesc driver profile (29-bit VESC frames on vcan0, sagging
#                            battery): converges, the plant sees the commanded u_a within quantisation.
# The binaries are dynamically linked: the guest reaches the host's libraries through /usr.
set(wmr_vcan_hil_script ${PROJECT_SOURCE_DIR}/tests/runtime/hil_check.py)
if(TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-sim
   AND EXISTS ${wmr_vcan_hil_script} AND EXISTS /usr/bin/python3)
  foreach(pair lockstep_s1:lockstep-s1 supervisor_pose_loss:pose-loss supervisor_estop:estop
               supervisor_driver_fault:driver-fault lockstep_s1_vesc:lockstep-s1-vesc)
    string(REPLACE ":" ";" pair ${pair})
    list(GET pair 0 name)
    list(GET pair 1 case)
    set(extra)
    # The supervisor and vesc cases need all 140 s (their recovery / convergence criteria need Scenario 1's
    # convergence after ~130 s): 100-190 s in the guest idle (31-58 % of a 330 s CTest timeout), so 600 s.
    set(guest_timeout 600)
    if(name STREQUAL "lockstep_s1")
      set(extra --tf 40)  # the first 40 s (2000 cycles): 94 s of lockstep in the guest for 140 s, 39 % of the timeout idle
      set(guest_timeout 300)
    endif()
    wmr_add_vcan_test(NAME ${name} TIMEOUT ${guest_timeout} VCAN 1
      COMMAND /usr/bin/python3 ${wmr_vcan_hil_script} ${case} --bus socketcan:vcan0 --no-netns ${extra}
              --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/${name}
              --firmware-bin $<TARGET_FILE:wmr-firmware> --emulator-bin $<TARGET_FILE:wmr-emulator>
              --hil-log-bin $<TARGET_FILE:wmr-hil-log> --sim-bin $<TARGET_FILE:wmr-sim>)
  endforeach()
  # issue 12, cia402: Scenario 1 with two emulated CiA 402 drives on vcan0 (tests/cia402/cia402_hil_check.py).
  wmr_add_vcan_test(NAME lockstep_s1_cia402 TIMEOUT 300 VCAN 1 LABELS drivers
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/cia402/cia402_hil_check.py s1 --bus socketcan:vcan0 --no-netns
            --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/lockstep_s1_cia402)
  # Real time on wheel odometry without a localisation node, over SocketCAN vcan0: the firmware's pose is
  # odometry of the drivers' own counters (native MotorStatus EncoderTicks, VESC STATUS_5 tachometer);
  # Fig. 3 for 10 s through scripts/run-main.sh --mode realtime (tests/localisation/odometry_hil_check.py
  # realtime-*): converges against the TRUE pose. ~30-40 s each (guest boot included). cia402 is not run here:
  # in the guest its drives' heartbeat consumer (0x1016) latches EMCY 0x8130 after the loop's missed cycles
  # (exit 4, motors off), as on the emulated board.
  foreach(profile native vesc)
    wmr_add_vcan_test(NAME odometry_realtime_${profile} TIMEOUT 120 VCAN 1 LABELS odometry
      COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/localisation/odometry_hil_check.py realtime-${profile}
              --bus socketcan:vcan0 --no-netns --root ${PROJECT_SOURCE_DIR} --bin-dir ${CMAKE_BINARY_DIR}
              --work ${CMAKE_CURRENT_BINARY_DIR}/odometry/${profile})
    # Alone (other tests' load would make it miss deadlines); a loop that still missed more than a quarter
    # of its cycles is not judged (exit 77: skipped, with the count).
    set_tests_properties(vcan.odometry_realtime_${profile} PROPERTIES RUN_SERIAL ON SKIP_RETURN_CODE 77)
  endforeach()
else()
  message(STATUS "vcan: no wmr-firmware/wmr-emulator/wmr-hil-log/wmr-sim or python3: no vcan hil tests")
endif()
