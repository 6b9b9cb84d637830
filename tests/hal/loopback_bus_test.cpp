// Tests of the in-process LoopbackBus/LoopbackHub: delivery to peers only, order, back-pressure, timeouts.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "hal/can/loopback_bus.hpp"

using namespace wmr::hal;

namespace {
CanFrame make(std::uint32_t id, std::uint8_t b0) {
  CanFrame f;
  f.id = id;
  f.dlc = 2;
  f.data[0] = b0;
  f.data[1] = static_cast<std::uint8_t>(id);
  return f;
}
}  // namespace

// Two endpoints see each other's frames, never their own.
TEST(LoopbackBus, PeersReceiveEachOthersFramesNotTheirOwn) {
  LoopbackHub hub;
  LoopbackBus a(hub);
  LoopbackBus b(hub);
  ASSERT_TRUE(a.is_open());
  ASSERT_TRUE(b.is_open());
  ASSERT_EQ(a.send(make(0x201, 1)), SendResult::kOk);
  CanFrame got;
  EXPECT_EQ(a.receive(got, 0), ReceiveResult::kTimeout);
  ASSERT_EQ(b.receive(got, 0), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, make(0x201, 1)));
  ASSERT_EQ(b.send(make(0x181, 2)), SendResult::kOk);
  EXPECT_EQ(b.receive(got, 0), ReceiveResult::kTimeout);
  ASSERT_EQ(a.receive(got, 0), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, make(0x181, 2)));
  EXPECT_EQ(a.counters().tx_ok, 1U);
  EXPECT_EQ(a.counters().rx_ok, 1U);
  EXPECT_EQ(b.counters().rx_ok, 1U);
}

// A hub with three endpoints delivers a frame to both others, in send order.
TEST(LoopbackBus, HubBroadcastsInOrder) {
  LoopbackHub hub;
  LoopbackBus a(hub), b(hub), c(hub);
  EXPECT_EQ(hub.attached(), 3U);
  for (std::uint8_t i = 0; i < 100; ++i) ASSERT_EQ(a.send(make(0x300, i)), SendResult::kOk);
  for (LoopbackBus* rx : {&b, &c}) {
    for (std::uint8_t i = 0; i < 100; ++i) {
      CanFrame got;
      ASSERT_EQ(rx->receive(got, 0), ReceiveResult::kOk);
      ASSERT_EQ(got.data[0], i);
    }
    CanFrame none;
    EXPECT_EQ(rx->receive(none, 0), ReceiveResult::kTimeout);
  }
}

// A full receiver ring is back-pressure: kWouldBlock, nothing delivered, counted; draining frees it.
TEST(LoopbackBus, FullQueueIsWouldBlockNotError) {
  LoopbackHub hub;
  LoopbackBus a(hub), b(hub);
  for (std::size_t i = 0; i < kLoopbackQueueCapacity; ++i) {
    ASSERT_EQ(a.send(make(0x201, static_cast<std::uint8_t>(i))), SendResult::kOk) << i;
  }
  EXPECT_EQ(a.send(make(0x201, 0xEE)), SendResult::kWouldBlock);
  a.note_dropped();
  EXPECT_EQ(a.counters().tx_would_block, 1U);
  EXPECT_EQ(a.counters().tx_dropped, 1U);
  EXPECT_EQ(a.counters().tx_error, 0U);
  EXPECT_EQ(b.pending(), kLoopbackQueueCapacity);
  CanFrame got;
  ASSERT_EQ(b.receive(got, 0), ReceiveResult::kOk);
  EXPECT_EQ(got.data[0], 0);
  EXPECT_EQ(a.send(make(0x201, 0xEF)), SendResult::kOk);
}

// Invalid frames and sends after a (injected) bus-off are errors; state and bus-off events are reported.
TEST(LoopbackBus, InvalidFrameAndBusOffAreErrors) {
  LoopbackHub hub;
  LoopbackBus a(hub), b(hub);
  CanFrame bad = make(0x800, 0);  // 12-bit id in a standard frame
  EXPECT_EQ(a.send(bad), SendResult::kError);
  bad = make(0x100, 0);
  bad.dlc = 9;
  EXPECT_EQ(a.send(bad), SendResult::kError);
  a.inject_state(BusState::kBusOff);
  EXPECT_EQ(a.state(), BusState::kBusOff);
  EXPECT_EQ(a.send(make(0x100, 0)), SendResult::kError);
  EXPECT_EQ(a.counters().bus_off_events, 1U);
  EXPECT_EQ(a.counters().tx_error, 3U);
  a.inject_state(BusState::kActive);
  EXPECT_EQ(a.send(make(0x100, 0)), SendResult::kOk);
}

// receive() waits up to the timeout, and wakes as soon as a frame arrives from another thread.
TEST(LoopbackBus, ReceiveTimesOutAndWakesOnArrival) {
  LoopbackHub hub;
  LoopbackBus a(hub), b(hub);
  CanFrame got;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(b.receive(got, 20'000'000), ReceiveResult::kTimeout);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(19));
  std::thread sender([&a] {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    (void)a.send(make(0x080, 9));
  });
  EXPECT_EQ(b.receive(got, 5'000'000'000), ReceiveResult::kOk);
  EXPECT_EQ(got.data[0], 9);
  sender.join();
}

// The hub has a fixed number of slots; closing frees one; closed endpoints fail cleanly.
TEST(LoopbackBus, HubCapacityAndClose) {
  LoopbackHub hub;
  LoopbackBus buses[kLoopbackMaxEndpoints];
  for (LoopbackBus& bus : buses) ASSERT_EQ(bus.open(hub), OpenStatus::kOk);
  LoopbackBus extra;
  EXPECT_EQ(extra.open(hub), OpenStatus::kHubFull);
  EXPECT_EQ(buses[0].open(hub), OpenStatus::kAlreadyOpen);
  buses[0].close();
  EXPECT_EQ(extra.open(hub), OpenStatus::kOk);
  CanFrame got;
  EXPECT_EQ(buses[0].receive(got, 0), ReceiveResult::kError);
  EXPECT_EQ(buses[0].send(make(1, 1)), SendResult::kError);
}

// Bytes beyond the DLC never leak through the bus.
TEST(LoopbackBus, BytesBeyondDlcAreZero) {
  LoopbackHub hub;
  LoopbackBus a(hub), b(hub);
  CanFrame f = make(0x10, 1);
  f.data[5] = 0x55;
  ASSERT_EQ(a.send(f), SendResult::kOk);
  CanFrame got;
  ASSERT_EQ(b.receive(got, 0), ReceiveResult::kOk);
  EXPECT_EQ(got.data[5], 0);
}
