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
