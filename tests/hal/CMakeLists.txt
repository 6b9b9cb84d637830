# tests/hal: the CAN HAL (bus backends, bus factory), the wire protocol and the clocks.

wmr_add_gtest(wmr_test_hal_protocol LABELS unit
  SOURCES protocol_test.cpp
  LIBS wmr_hal_protocol)

# E2E protection of the safety frames (CRC-8 SAE J1850, the per-stream receiver).
wmr_add_gtest(wmr_test_hal_e2e LABELS unit
  SOURCES e2e_test.cpp
  LIBS wmr_hal_protocol)
# Label fault: the whole binary as one test (gtest_discover_tests of CMake 3.25 drops a second label).
add_test(NAME fault.hal_e2e COMMAND wmr_test_hal_e2e)
set_tests_properties(fault.hal_e2e PROPERTIES LABELS fault)

wmr_add_gtest(wmr_test_hal_loopback LABELS unit
  SOURCES loopback_bus_test.cpp
  LIBS wmr_hal_can)

wmr_add_gtest(wmr_test_hal_clock LABELS unit
  SOURCES clock_test.cpp
  LIBS wmr_hal_clock)

# The lockstep waits' bounded busy-poll (hal/can/spin_wait.hpp, issue 14).
wmr_add_gtest(wmr_test_hal_spin_wait LABELS unit
  SOURCES spin_wait_test.cpp
  LIBS wmr_hal_can wmr_hal_clock)

# The C++ protocol table and encoders against the DBC, decoded by canmatrix (Debian python3-canmatrix).
add_executable(wmr_protocol_dump protocol_dump.cpp)
wmr_host_target(wmr_protocol_dump)
target_link_libraries(wmr_protocol_dump PRIVATE wmr_hal_protocol)
wmr_target_runner(wmr_protocol_dump protocol_dump_runner)
add_test(NAME wmr_protocol_dbc_canmatrix
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/protocol_dbc_check.py ${WMR_PROTOCOL_DBC}
          ${protocol_dump_runner})
set_tests_properties(wmr_protocol_dbc_canmatrix PROPERTIES LABELS unit)

# Docs and DBC agree: the FaultReason table of hal/protocol/README.md equals the DBC's VAL_ table.
add_test(NAME wmr_protocol_docs_fault_reasons
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/protocol_docs_check.py
          ${PROJECT_SOURCE_DIR}/hal/protocol/README.md ${WMR_PROTOCOL_DBC})
set_tests_properties(wmr_protocol_docs_fault_reasons PROPERTIES LABELS unit)

wmr_add_gtest(wmr_test_hal_udp_wire LABELS unit
  SOURCES udp_wire_test.cpp
  LIBS wmr_hal_can)

wmr_add_gtest(wmr_test_hal_socketcan_logic LABELS unit
  SOURCES socketcan_logic_test.cpp
  LIBS wmr_hal_can)

wmr_add_gtest(wmr_test_hal_bus_factory LABELS unit
  SOURCES bus_factory_test.cpp
  LIBS wmr_hal_can)

# UdpMulticastBus on real sockets: never on the host network. Not discovered test by test: the whole
# binary runs inside a private network namespace (run_in_netns.sh: unshare -n, lo up, 224/4 via lo).
add_executable(wmr_test_hal_udp_netns udp_multicast_bus_test.cpp)
wmr_host_target(wmr_test_hal_udp_netns)
target_link_libraries(wmr_test_hal_udp_netns PRIVATE wmr_hal_can GTest::gtest GTest::gtest_main)
wmr_target_runner(wmr_test_hal_udp_netns udp_netns_runner)
add_test(NAME wmr_hal_udp_multicast_netns
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_netns.sh ${udp_netns_runner})
set_tests_properties(wmr_hal_udp_multicast_netns PROPERTIES LABELS unit TIMEOUT 120)

# Interop with python-can 4.1 (Debian python3-can) over the UDP bus, both directions, in a private netns.
add_executable(wmr_udp_interop_peer udp_interop_peer.cpp)
wmr_host_target(wmr_udp_interop_peer)
target_link_libraries(wmr_udp_interop_peer PRIVATE wmr_hal_can wmr_hal_protocol)
add_test(NAME wmr_hal_udp_python_can_interop
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/udp_interop.sh $<TARGET_FILE:wmr_udp_interop_peer>
          ${CMAKE_CURRENT_SOURCE_DIR}/python_can_peer.py ${WMR_PROTOCOL_DBC})
set_tests_properties(wmr_hal_udp_python_can_interop PROPERTIES LABELS hil TIMEOUT 60)
# The same with python-can's defaults: `can.Bus(interface="udp_multicast")` (IPv6 group) and our bus string
# "udp_multicast" (no channel: python-can's default).
add_test(NAME wmr_hal_udp_python_can_interop_ipv6_default
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/udp_interop.sh $<TARGET_FILE:wmr_udp_interop_peer>
          ${CMAKE_CURRENT_SOURCE_DIR}/python_can_peer.py ${WMR_PROTOCOL_DBC} udp_multicast default)
set_tests_properties(wmr_hal_udp_python_can_interop_ipv6_default PROPERTIES LABELS hil TIMEOUT 60)

# SocketCanBus on a real vcan0: its own static executable, NOT discovered here (this kernel has no CAN);
# tests/vcan runs it in the user-mode Linux guest (vcan.socketcan_vcan). Skips cleanly without vcan0.
add_executable(wmr_test_socketcan_vcan socketcan_vcan_test.cpp)
wmr_host_target(wmr_test_socketcan_vcan)
target_link_libraries(wmr_test_socketcan_vcan PRIVATE wmr_hal_can GTest::gtest GTest::gtest_main)
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")  # sanitizer runtimes cannot link statically (no vcan tests there)
  target_link_options(wmr_test_socketcan_vcan PRIVATE -static)
endif()

wmr_add_gtest(wmr_test_hal_strict_number LABELS unit
  SOURCES strict_number_test.cpp
  LIBS wmr_hal_util)

# The one JSON writer (hal/util/json_writer.hpp): valid JSON always, non-finite numbers as null + warning.
wmr_add_gtest(wmr_test_hal_json_writer LABELS "unit;fault"
  SOURCES json_writer_test.cpp
  LIBS wmr_hal_util)
