// Tests of the kernel-free SocketCAN logic (frame conversion, filters, error frames -> bus state, errno
// mapping, timestamps from control messages). Runs on any kernel; the real socket is tested on vcan0 by
// wmr_test_socketcan_vcan.
#include <gtest/gtest.h>

#include <linux/can/raw.h>

#include <cerrno>
#include <cstring>

#include "hal/can/socket_util.hpp"
#include "hal/can/socketcan_bus.hpp"
#include "hal/can/socketcan_logic.hpp"

using namespace wmr::hal;
namespace sc = wmr::hal::socketcan;

namespace {
can_frame error_frame(canid_t cls, std::uint8_t ctrl = 0) {
  can_frame e{};
  e.can_id = CAN_ERR_FLAG | cls;
  e.len = CAN_ERR_DLC;
  e.data[1] = ctrl;
  return e;
}
}  // namespace

// Standard, extended, RTR and error frames map to can_id flags and back without loss.
TEST(SocketCanLogic, FrameConversionRoundTrips) {
  CanFrame f;
  f.id = 0x201;
  f.dlc = 4;
  f.data = {1, 2, 3, 4, 0, 0, 0, 0};
  can_frame k{};
  ASSERT_TRUE(sc::to_kernel(f, k));
  EXPECT_EQ(k.can_id, 0x201U);
  EXPECT_EQ(k.len, 4);
  EXPECT_EQ(k.data[3], 4);
  EXPECT_EQ(k.data[4], 0);
  CanFrame back;
  ASSERT_TRUE(sc::from_kernel(k, back));
  EXPECT_TRUE(same_content(f, back));

  f.id = 0x1ABCDEF0;
  f.extended = true;
  f.rtr = true;
  ASSERT_TRUE(sc::to_kernel(f, k));
  EXPECT_EQ(k.can_id, 0x1ABCDEF0U | CAN_EFF_FLAG | CAN_RTR_FLAG);
  ASSERT_TRUE(sc::from_kernel(k, back));
  EXPECT_TRUE(same_content(f, back));

  can_frame e = error_frame(CAN_ERR_BUSOFF);
  ASSERT_TRUE(sc::from_kernel(e, back));
  EXPECT_TRUE(back.error);
  EXPECT_FALSE(back.extended);
  EXPECT_EQ(back.id, CAN_ERR_BUSOFF);
}

// Invalid frames are not converted; kernel frames with len > 8 are rejected.
TEST(SocketCanLogic, InvalidFramesAreRefused) {
  CanFrame f;
  f.id = 0x800;
  can_frame k{};
  EXPECT_FALSE(sc::to_kernel(f, k));
  f.id = 1;
  f.dlc = 9;
  EXPECT_FALSE(sc::to_kernel(f, k));
  k.can_id = 1;
  k.len = 9;
  CanFrame out;
  EXPECT_FALSE(sc::from_kernel(k, out));
}

// One exact-match filter per id (id bits, EFF and RTR flags compared); too many or out-of-range ids fail.
TEST(SocketCanLogic, FiltersMatchExactlyOurIds) {
  const std::uint32_t ids[] = {0x181, 0x182, 0x300};
  std::array<can_filter, sc::kMaxFilters> out{};
  ASSERT_EQ(sc::make_filters(ids, false, out), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(out[i].can_id, ids[i]);
    EXPECT_EQ(out[i].can_mask, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
    // The kernel's rule: match if (received_id & mask) == (filter_id & mask).
    const auto matches = [&](canid_t rx) { return (rx & out[i].can_mask) == (out[i].can_id & out[i].can_mask); };
    EXPECT_TRUE(matches(ids[i]));
    EXPECT_FALSE(matches(ids[i] + 1));
    EXPECT_FALSE(matches(ids[i] | CAN_EFF_FLAG));
    EXPECT_FALSE(matches(ids[i] | CAN_RTR_FLAG));
  }
  const std::uint32_t bad[] = {0x800};
  EXPECT_EQ(sc::make_filters(bad, false, out), 0U);
  std::array<can_filter, 2> small{};
  EXPECT_EQ(sc::make_filters(ids, false, small), 0U);
  EXPECT_EQ(sc::make_filters({}, false, out), 0U);
  const std::uint32_t ext[] = {0x1ABCDEF0};
  ASSERT_EQ(sc::make_filters(ext, true, out), 1U);
  EXPECT_EQ(out[0].can_id, 0x1ABCDEF0U | CAN_EFF_FLAG);
}

// Error frames move the state: warning, passive, bus-off (sticky until restarted), back to active.
TEST(SocketCanLogic, ErrorFramesDriveTheBusState) {
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING), BusState::kActive), BusState::kWarning);
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE), BusState::kWarning), BusState::kPassive);
  EXPECT_EQ(
      sc::next_state(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE | CAN_ERR_CRTL_TX_WARNING), BusState::kActive),
      BusState::kPassive);
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE), BusState::kPassive), BusState::kActive);
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_BUSOFF), BusState::kPassive), BusState::kBusOff);
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE), BusState::kBusOff), BusState::kBusOff);
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_RESTARTED), BusState::kBusOff), BusState::kActive);
  EXPECT_EQ(sc::next_state(error_frame(CAN_ERR_PROT | CAN_ERR_BUSERROR), BusState::kWarning), BusState::kWarning);
  can_frame data{};
  data.can_id = CAN_ERR_BUSOFF;  // a data frame with id 0x40: not an error frame
  EXPECT_EQ(sc::next_state(data, BusState::kActive), BusState::kActive);
}

// The receive path's bookkeeping: data frames counted rx_ok, error frames counted and (by default)
// consumed, a bus-off counted once per transition, oversize frames rejected.
TEST(SocketCanLogic, ReceiveBookkeepingWithoutASocket) {
  SocketCanBus bus;  // never opened: only the frame logic is used
  CanFrame out;
  bool rejected = false;
  can_frame d{};
  d.can_id = 0x181;
  d.len = 8;
  ASSERT_TRUE(bus.handle_kernel_frame(d, 123, out, rejected));
  EXPECT_EQ(out.id, 0x181U);
  EXPECT_EQ(out.timestamp_ns, 123);
  EXPECT_FALSE(bus.handle_kernel_frame(error_frame(CAN_ERR_BUSOFF), 0, out, rejected));
  EXPECT_FALSE(rejected);
  EXPECT_EQ(bus.state(), BusState::kBusOff);
  EXPECT_FALSE(bus.handle_kernel_frame(error_frame(CAN_ERR_BUSOFF), 0, out, rejected));
  EXPECT_FALSE(bus.handle_kernel_frame(error_frame(CAN_ERR_RESTARTED), 0, out, rejected));
  EXPECT_EQ(bus.state(), BusState::kActive);
  EXPECT_FALSE(bus.handle_kernel_frame(error_frame(CAN_ERR_BUSOFF), 0, out, rejected));
  d.len = 9;
  EXPECT_FALSE(bus.handle_kernel_frame(d, 0, out, rejected));
  EXPECT_TRUE(rejected);
  EXPECT_EQ(bus.counters().rx_ok, 1U);
  EXPECT_EQ(bus.counters().error_frames, 4U);
  EXPECT_EQ(bus.counters().bus_off_events, 2U);
  EXPECT_EQ(bus.counters().rx_rejected, 1U);
}

// errno mapping: back-pressure is kWouldBlock, not kError.
TEST(SocketCanLogic, ErrnoMapping) {
  EXPECT_EQ(socket_util::map_send_errno(ENOBUFS), SendResult::kWouldBlock);
  EXPECT_EQ(socket_util::map_send_errno(EAGAIN), SendResult::kWouldBlock);
  EXPECT_EQ(socket_util::map_send_errno(EWOULDBLOCK), SendResult::kWouldBlock);
  EXPECT_EQ(socket_util::map_send_errno(ENETDOWN), SendResult::kError);
  EXPECT_EQ(socket_util::map_send_errno(EBADF), SendResult::kError);
  EXPECT_EQ(socket_util::map_receive_errno(EAGAIN), ReceiveResult::kTimeout);
  EXPECT_EQ(socket_util::map_receive_errno(ENETDOWN), ReceiveResult::kError);
}

// SO_TIMESTAMPNS control messages are parsed; absence or garbage gives 0.
TEST(SocketCanLogic, TimestampFromControlMessage) {
  alignas(cmsghdr) std::uint8_t control[socket_util::kTimestampCmsgSpace] = {};
  msghdr msg{};
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  cmsghdr* c = CMSG_FIRSTHDR(&msg);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SCM_TIMESTAMPNS;
  c->cmsg_len = CMSG_LEN(sizeof(timespec));
  timespec ts{1700000000, 123456789};
  std::memcpy(CMSG_DATA(c), &ts, sizeof ts);
  EXPECT_EQ(socket_util::timestamp_ns_from_cmsg(msg), 1700000000123456789LL);
  ts.tv_nsec = 1000000000;
  std::memcpy(CMSG_DATA(c), &ts, sizeof ts);
  EXPECT_EQ(socket_util::timestamp_ns_from_cmsg(msg), 0);
  msghdr none{};
  EXPECT_EQ(socket_util::timestamp_ns_from_cmsg(none), 0);
}

// On this machine (no AF_CAN) open() fails cleanly with a value, never a crash; bad names are refused.
TEST(SocketCanLogic, OpenFailsCleanlyWithoutTheInterface) {
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.iface = "wmrnonexist0";
  const OpenStatus st = bus.open(cfg);
  EXPECT_TRUE(st == OpenStatus::kUnsupported || st == OpenStatus::kNoSuchInterface) << to_string(st);
  EXPECT_FALSE(bus.is_open());
  cfg.iface = "";
  EXPECT_EQ(bus.open(cfg), OpenStatus::kBadAddress);
  cfg.iface = "a_name_longer_than_ifnamsiz";
  EXPECT_EQ(bus.open(cfg), OpenStatus::kBadAddress);
  CanFrame f;
  EXPECT_EQ(bus.send(f), SendResult::kError);
  EXPECT_EQ(bus.receive(f, 0), ReceiveResult::kError);
}

// SO_RXQ_OVFL control messages give the kernel's drop counter; absent, nothing is reported.
TEST(SocketCanLogic, DropCounterFromControlMessage) {
  alignas(cmsghdr) std::uint8_t control[socket_util::kTimestampCmsgSpace + socket_util::kDropCounterCmsgSpace] = {};
  msghdr msg{};
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  cmsghdr* c = CMSG_FIRSTHDR(&msg);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SCM_TIMESTAMPNS;
  c->cmsg_len = CMSG_LEN(sizeof(timespec));
  c = CMSG_NXTHDR(&msg, c);
  ASSERT_NE(c, nullptr);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SO_RXQ_OVFL;
  c->cmsg_len = CMSG_LEN(sizeof(std::uint32_t));
  const std::uint32_t drops = 4242;
  std::memcpy(CMSG_DATA(c), &drops, sizeof drops);
  std::uint32_t got = 0;
  ASSERT_TRUE(socket_util::drop_counter_from_cmsg(msg, got));
  EXPECT_EQ(got, 4242U);
  msghdr none{};
  EXPECT_FALSE(socket_util::drop_counter_from_cmsg(none, got));
}
