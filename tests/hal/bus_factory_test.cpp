// Tests of open_bus()/parse_bus_spec(): the three schemes, python-can's names, IPv4/IPv6 channels, clear errors
// for anything else, in-place storage.
#include <gtest/gtest.h>

#include <arpa/inet.h>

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
  ASSERT_EQ(parse_bus_spec("udp:", s), OpenStatus::kOk);  // python-can's IPv4 defaults
  ASSERT_EQ(parse_bus_spec("socketcan:vcan0", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kSocketCan);
  EXPECT_EQ(s.argument, "vcan0");
}

// python-can's interface names (`-i INTERFACE -c CHANNEL` = "INTERFACE:CHANNEL") and candump's bare
// interface names are aliases; "udp_multicast" alone is python-can's default channel, the IPv6 group.
TEST(BusFactory, AcceptsPythonCanNamesAndBareInterfaces) {
  BusSpec s;
  ASSERT_EQ(parse_bus_spec("udp_multicast:239.74.163.2", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kUdpMulticast);
  EXPECT_EQ(s.argument, "239.74.163.2");
  ASSERT_EQ(parse_bus_spec("udp_multicast", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kUdpMulticast);
  EXPECT_EQ(s.argument, kUdpDefaultGroupV6);
  ASSERT_EQ(parse_bus_spec("udp_multicast:", s), OpenStatus::kOk);
  EXPECT_EQ(s.argument, kUdpDefaultGroupV6);
  ASSERT_EQ(parse_bus_spec("udp", s), OpenStatus::kOk);  // ours: the IPv4 default
  EXPECT_EQ(s.argument, "");
  ASSERT_EQ(parse_bus_spec("virtual", s), OpenStatus::kOk);
  EXPECT_EQ(s.kind, BusKind::kLoopback);
  for (const char* iface : {"can0", "vcan0", "slcan0"}) {
    ASSERT_EQ(parse_bus_spec(iface, s), OpenStatus::kOk) << iface;
    EXPECT_EQ(s.kind, BusKind::kSocketCan);
    EXPECT_EQ(s.argument, iface);
  }
}

// Channels: IPv4[:PORT], bare IPv6 (python-can's channel), [IPv6][:PORT].
TEST(BusFactory, UdpChannelsIpv4AndIpv6) {
  UdpMulticastConfig c;
  ASSERT_EQ(parse_udp_channel("", c), OpenStatus::kOk);
  EXPECT_EQ(c.family, AF_INET);
  EXPECT_EQ(ntohl(c.group.s_addr), 0xEF4AA302U);  // 239.74.163.2
  EXPECT_EQ(c.port, kUdpDefaultPort);
  ASSERT_EQ(parse_udp_channel("239.1.2.3:5000", c), OpenStatus::kOk);
  EXPECT_EQ(c.port, 5000);
  ASSERT_EQ(parse_udp_channel(kUdpDefaultGroupV6, c), OpenStatus::kOk);
  EXPECT_EQ(c.family, AF_INET6);
  EXPECT_EQ(c.port, kUdpDefaultPort);  // the previous call's port does not leak
  EXPECT_EQ(c.group6.s6_addr[0], 0xFF);
  EXPECT_EQ(c.group6.s6_addr[1], 0x15);
  EXPECT_EQ(c.group6.s6_addr[15], 0x73);
  ASSERT_EQ(parse_udp_channel("[ff15::1]:43114", c), OpenStatus::kOk);
  EXPECT_EQ(c.family, AF_INET6);
  EXPECT_EQ(c.port, 43114);
  EXPECT_EQ(c.group6.s6_addr[15], 0x01);
  ASSERT_EQ(parse_udp_channel("[ff02::1]", c), OpenStatus::kOk);
  EXPECT_EQ(c.port, kUdpDefaultPort);
  for (const char* bad : {"[ff15::1", "[ff15::1]x", "[ff15::1]:", "[ff15::1]:0", "[fe80::1]", "::1", "2001:db8::1",
                          "[239.74.163.2]", "ff15::1:99999x", "ff15:::1"}) {
    EXPECT_EQ(parse_udp_channel(bad, c), OpenStatus::kBadAddress) << bad;
  }
}

// Unknown schemes are kBadSpec; bad groups, ports and interface names are kBadAddress.
TEST(BusFactory, RejectsEverythingElseWithAClearError) {
  BusSpec s;
  for (const char* bad : {"", "loopback:", "virtual:x", "tcp:1.2.3.4", "serial:/dev/ttyS0", "a/b", "a/b0",
                          "a_very_long_interface_name0", "nonsense", "Loopback", "lopback"}) {
    EXPECT_EQ(parse_bus_spec(bad, s), OpenStatus::kBadSpec) << bad;
  }
  for (const char* bad : {"udp:10.0.0.1", "udp:239.74.163.2:0", "udp:239.74.163.2:65536", "udp:239.74.163.2:x",
                          "udp:239.74.163", "udp:2001:db8::1", "udp:239.74.163.2:", "udp_multicast:10.0.0.1",
                          "socketcan", "socketcan:", "socketcan:a_very_long_interface_name", "socketcan:vcan0/x"}) {
    EXPECT_EQ(parse_bus_spec(bad, s), OpenStatus::kBadAddress) << bad;
  }
  BusStorage storage;
  EXPECT_EQ(open_bus("serial:/dev/ttyS0", storage), OpenStatus::kBadSpec);
  EXPECT_EQ(storage.bus(), nullptr);
  EXPECT_STRNE(to_string(OpenStatus::kBadSpec), "unknown");
  EXPECT_EQ(open_bus("loopback", storage), OpenStatus::kNoHub);  // no hub given: nothing in-process to join
  EXPECT_EQ(storage.bus(), nullptr);
  EXPECT_STRNE(to_string(OpenStatus::kNoHub), "unknown");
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
