# board: the aarch64-static wmr-firmware and wmr-emulator on an emulated onboard computer
# (tools/board/run-in-board.sh: qemu-system-aarch64 -M virt, Debian's arm64 kernel, SJA1000 CAN controllers
# can0/can1 on one qemu CAN bus). Label board; only in the aarch64-static build (ctest --preset board), one
# guest boot per test, the tests one at a time (RESOURCE_LOCK: the real-time figures are those of an
# otherwise idle guest). tests/board/board_check.py says what each group checks.
#   board.image        fetch the Debian arm64 packages (cached) and build the guest image: the fixture
#   board.unit_verify  install.sh --root into a staging tree (the waypoint robot), systemd-analyze verify
#   board.bringup      can0/can1 as deploy/ says; a frame from can0 arrives on can1
#   board.loop         native, vesc, cia402: lockstep 50 Hz, real time 50 and 100 Hz; converges, counters
#   board.burst        10,000 foreign frames from can2 during a real-time run
#   board.deploy       install.sh in the guest, the unit's ExecStart, stopped by SIGTERM
# WMR_BOARD_KERNEL=rt runs them on Debian's PREEMPT_RT arm64 kernel instead.
if(NOT (CMAKE_CROSSCOMPILING AND WMR_STATIC AND CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64"))
  return()
endif()
option(WMR_BOARD_TESTS "Register the board tests (qemu-system-aarch64 guest)" ON)
set(WMR_BOARD_KERNEL "arm64" CACHE STRING "Guest kernel of the board tests: arm64 | rt (PREEMPT_RT)")
if(NOT WMR_BOARD_TESTS OR NOT TARGET wmr-firmware OR NOT TARGET wmr-emulator)
  message(STATUS "board: no board tests (WMR_BOARD_TESTS off, or no wmr-firmware/wmr-emulator)")
  return()
endif()
find_program(WMR_HOST_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT WMR_HOST_PYTHON3)
  message(STATUS "board: no /usr/bin/python3: no board tests")
  return()
endif()
set(board_runner ${PROJECT_SOURCE_DIR}/tools/board/run-in-board.sh)
set(board_check ${CMAKE_CURRENT_SOURCE_DIR}/board_check.py)
set(board_work ${CMAKE_CURRENT_BINARY_DIR})

add_test(NAME board.image COMMAND ${board_runner} --build-dir ${CMAKE_BINARY_DIR} --kernel ${WMR_BOARD_KERNEL} --prepare)
set_tests_properties(board.image PROPERTIES LABELS board FIXTURES_SETUP wmr_board_image TIMEOUT 600)

add_test(NAME board.unit_verify
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/unit_verify.sh $<TARGET_FILE:wmr-firmware> ${board_work}/unit_verify)
set_tests_properties(board.unit_verify PROPERTIES LABELS board TIMEOUT 120)

set(board_common --build-dir ${CMAKE_BINARY_DIR} --bin-dir ${CMAKE_BINARY_DIR} --kernel ${WMR_BOARD_KERNEL})
add_test(NAME board.bringup COMMAND ${WMR_HOST_PYTHON3} ${board_check} bringup ${board_common} --timeout 240
                                    --work ${board_work}/bringup)
add_test(NAME board.loop COMMAND ${WMR_HOST_PYTHON3} ${board_check} loop ${board_common} --timeout 900
                                 --work ${board_work}/loop
                                 --cases native:lockstep:50:10 vesc:lockstep:50:10 cia402:lockstep:50:10
                                         native:realtime:50:10 native:realtime:100:10 vesc:realtime:50:10
                                         vesc:realtime:100:10 cia402:realtime:50:10 cia402:realtime:100:10)
add_test(NAME board.burst COMMAND ${WMR_HOST_PYTHON3} ${board_check} burst ${board_common} --timeout 300
                                  --work ${board_work}/burst --cases native:realtime:50:10 --burst-frames 10000)
add_test(NAME board.deploy COMMAND ${WMR_HOST_PYTHON3} ${board_check} deploy ${board_common} --timeout 300
                                   --work ${board_work}/deploy --seconds 15)
foreach(t bringup loop burst deploy)
  set(timeout 330)
  if(t STREQUAL "loop")
    set(timeout 930)
  endif()
  set_tests_properties(board.${t} PROPERTIES LABELS board FIXTURES_REQUIRED wmr_board_image
                       RESOURCE_LOCK wmr_board TIMEOUT ${timeout})
endforeach()
