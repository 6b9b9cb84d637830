// Tests of open_bus()/parse_bus_spec(): the three schemes, clear errors for anything else, in-place storage.
#include <gtest/gtest.h>

#include "hal/can/bus_factory.hpp"

using namespace wmr::hal;

// The accepted spellings parse to their backend and argument.
TEST(BusFactory, ParsesTheThreeSchemes) {
  BusSpec s;
  ASSERT_EQ(parse_bus_spec("loopback", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kLoopback);
  ASSERT_EQ(parse_bus_spec("udp:239.74.163.2", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kUdpMulticast);
  EXPECT_EQ(s.argument, "239.74.163.2");
  ASSERT_EQ(parse_bus_spec("udp:239.1.2.3:5000", s), OpenStatus::kOk);
  ASSERT_EQ(parse_bus_spec("udp:", s), OpenStatus::kOk);  // python-can's defaults
  ASSERT_EQ(parse_bus_spec("socketcan:vcan0", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kSocketCan);
  EXPECT_EQ(s.argument, "vcan0");
}

// Unknown schemes are kBadSpec; bad groups, ports and interface names are kBadAddress.
TEST(BusFactory, RejectsEverythingElseWithAClearError) {
  BusSpec s;
  for (const char* bad : {"", "can0", "loopback:", "Loopback", "udp", "tcp:1.2.3.4", "socketcan", "virtual"}) {
    EXPECT_EQ(parse_bus_spec(bad, s), OpenStatus::kBadSpec) << bad;
  }
  for (const char* bad : {"udp:10.0.0.1", "udp:239.74.163.2:0", "udp:239.74.163.2:65536", "udp:239.74.163.2:x",
                          "udp:239.74.163", "udp:ff15::1", "udp:239.74.163.2:", "socketcan:",
                          "socketcan:a_very_long_interface_name", "socketcan:vcan0/x"}) {
    EXPECT_EQ(parse_bus_spec(bad, s), OpenStatus::kBadAddress) << bad;
  }
  BusStorage storage;
  EXPECT_EQ(open_bus("serial:/dev/ttyS0", storage), OpenStatus::kBadSpec);
  EXPECT_EQ(storage.bus(), nullptr);
  EXPECT_STRNE(to_string(OpenStatus::kBadSpec), "unknown");
}

// "loopback" opens in place on the given hub; two storages talk to each other; reset closes.
TEST(BusFactory, LoopbackThroughTheFactory) {
  LoopbackHub hub;
  BusOptions opt;
  opt.hub = &hub;
  BusStorage a, b;
  ASSERT_EQ(open_bus("loopback", a, opt), OpenStatus::kOk);
  ASSERT_EQ(open_bus("loopback", b, opt), OpenStatus::kOk);
  EXPECT_EQ(a.kind(), BusKind::kLoopback);
  EXPECT_EQ(hub.attached(), 2U);
  CanFrame f;
  f.id = 0x80;
  f.dlc = 1;
  ASSERT_EQ(a.bus()->send(f), SendResult::kOk);
  CanFrame got;
  ASSERT_EQ(b.bus()->receive(got, 0), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x80U);
  b.reset();
  EXPECT_EQ(hub.attached(), 1U);
  EXPECT_EQ(b.bus(), nullptr);
  // Re-opening a storage closes what it held first.
  ASSERT_EQ(open_bus("loopback", a, opt), OpenStatus::kOk);
  EXPECT_EQ(hub.attached(), 1U);
}

// "socketcan:" on a kernel without CAN (or without the interface) is an error value and no bus.
TEST(BusFactory, SocketCanWithoutKernelSupportIsAnErrorValue) {
  BusStorage s;
  const OpenStatus st = open_bus("socketcan:wmrnonexist0", s);
  EXPECT_TRUE(st == OpenStatus::kUnsupported || st == OpenStatus::kNoSuchInterface) << to_string(st);
  EXPECT_EQ(s.bus(), nullptr);
}
