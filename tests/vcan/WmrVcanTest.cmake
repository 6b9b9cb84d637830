# vcan tests: commands that need real SocketCAN (vcan0, vcan1) run inside a user-mode Linux guest
# through tools/vcan-vm/run-in-vcan-guest.sh, or natively where the host has vcan0 itself.
#
# wmr_add_vcan_test(NAME <name> COMMAND <target-or-path> [ARGS...]
#                   [TIMEOUT <s>] [VCAN <count>] [LABELS <extra labels...>] [ALLOW_SKIP])
#   Registers the CTest "vcan.<name>" (label vcan) that runs COMMAND with ARGS once, in one guest boot.
#   COMMAND is an executable target (its file is used, and ARGS may hold generator expressions such as
#   $<TARGET_FILE:other>) or a path: a shell script (#!/bin/sh is busybox sh; #!/usr/bin/env bash works,
#   the host's /usr is visible read-only) that may start several processes with & and wait for them.
#   Paths are the same in the guest as on the host (source and build trees are mounted at their places).
#   Binaries are best linked statically (wmr_vcan_static(<target>)); dynamic ones work through the
#   host's /usr. The test fails on a non-zero exit in the guest, on a guest that does not finish within
#   TIMEOUT seconds (default 120), and, unless ALLOW_SKIP, when GoogleTest reports a skipped test
#   (a skip inside the guest means vcan0 was not found: never a silent pass).
#   The guest exports WMR_VCAN_GUEST=1, WMR_VCAN_IFACES ("vcan0 vcan1"), WMR_SOURCE_DIR, WMR_BUILD_DIR.

set(WMR_VCAN_RUNNER ${PROJECT_SOURCE_DIR}/tools/vcan-vm/run-in-vcan-guest.sh CACHE FILEPATH
    "Runs a command on vcan0 in a user-mode Linux guest (or natively where the host has vcan0)")

# Native runs share the host's vcan0, so they must not overlap; guests each have their own.
if(EXISTS /sys/class/net/vcan0)
  set(WMR_VCAN_HOST_NATIVE ON)
  message(STATUS "vcan: the host has vcan0: vcan tests run natively (serialised)")
else()
  set(WMR_VCAN_HOST_NATIVE OFF)
endif()

# wmr_vcan_static(<target>): link an executable fully static, so it needs nothing from the guest.
function(wmr_vcan_static tgt)
  target_link_options(${tgt} PRIVATE -static)
endfunction()

# Boots nothing: builds (or finds cached) the guest image once, as a fixture every vcan test requires,
# so that a missing guest kernel is one clear failure and preparation time is measured on its own.
if(NOT TEST vcan.guest_image)
  add_test(NAME vcan.guest_image
           COMMAND ${WMR_VCAN_RUNNER} --build-dir ${CMAKE_BINARY_DIR} --prepare)
  set_tests_properties(vcan.guest_image PROPERTIES
    LABELS vcan FIXTURES_SETUP wmr_vcan_guest TIMEOUT 120)
endif()

function(wmr_add_vcan_test)
  cmake_parse_arguments(ARG "ALLOW_SKIP" "NAME;TIMEOUT;VCAN" "COMMAND;LABELS" ${ARGN})
  if(NOT ARG_NAME OR NOT ARG_COMMAND)
    message(FATAL_ERROR "wmr_add_vcan_test: NAME and COMMAND are required")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  if(NOT ARG_VCAN)
    set(ARG_VCAN 2)
  endif()
  list(POP_FRONT ARG_COMMAND cmd)
  if(TARGET ${cmd})
    set(cmd $<TARGET_FILE:${cmd}>)
  elseif(NOT IS_ABSOLUTE ${cmd})
    set(cmd ${CMAKE_CURRENT_SOURCE_DIR}/${cmd})
  endif()
  set(test vcan.${ARG_NAME})
  add_test(NAME ${test}
           COMMAND ${WMR_VCAN_RUNNER} --build-dir ${CMAKE_BINARY_DIR} --timeout ${ARG_TIMEOUT}
                   --vcan ${ARG_VCAN} -- ${cmd} ${ARG_COMMAND})
  math(EXPR ctest_timeout "${ARG_TIMEOUT} + 30")
  set_tests_properties(${test} PROPERTIES
    LABELS "vcan;${ARG_LABELS}"
    TIMEOUT ${ctest_timeout}
    FIXTURES_REQUIRED wmr_vcan_guest)
  if(NOT ARG_ALLOW_SKIP)
    set_tests_properties(${test} PROPERTIES FAIL_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
  if(WMR_VCAN_HOST_NATIVE)
    set_tests_properties(${test} PROPERTIES RESOURCE_LOCK wmr_host_vcan)
  endif()
endfunction()
