// Tests of UdpMulticastBus over real sockets. They run ONLY inside a private network namespace
// (CTest wraps this binary in run_in_netns.sh); anywhere else every test skips itself.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <ctime>
#include <thread>
#include <vector>

#include "hal/can/bus_factory.hpp"
#include "hal/can/udp_multicast_bus.hpp"
#include "hal/can/udp_wire.hpp"
#include "netns_guard.hpp"

using namespace wmr::hal;

namespace {

constexpr std::int64_t kMs = 1'000'000;

class UdpBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!wmr::test::in_private_netns()) GTEST_SKIP() << "not in a private network namespace (run_in_netns.sh)";
  }
  static UdpMulticastConfig config(std::uint16_t port = kUdpDefaultPort) {
    UdpMulticastConfig c;
    EXPECT_EQ(parse_udp_channel("239.74.163.2", c), OpenStatus::kOk);
    c.port = port;
    return c;
  }
};

CanFrame make(std::uint32_t id, std::uint8_t seq) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  for (std::uint8_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(seq + i);
  return f;
}

// Sends a raw datagram to the group, as a foreign (possibly broken) sender would.
void send_raw(const std::vector<std::uint8_t>& bytes, std::uint16_t port = kUdpDefaultPort) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  inet_pton(AF_INET, "239.74.163.2", &to.sin_addr);
  ASSERT_EQ(sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
            static_cast<ssize_t>(bytes.size()));
  close(fd);
}

}  // namespace

// Two buses in one namespace see each other's frames, in order; each drops its own echoes, in the kernel
// (socket filter: nothing reaches user space) or, with the filter off, in receive().
TEST_F(UdpBusTest, PeersExchangeFramesAndDropTheirOwnEchoes) {
  for (const bool kernel_filter : {true, false}) {
    SCOPED_TRACE(kernel_filter ? "kernel echo filter" : "user-space echo filter");
    UdpMulticastConfig c = config();
    c.kernel_echo_filter = kernel_filter;
    UdpMulticastBus a, b;
    ASSERT_EQ(a.open(c), OpenStatus::kOk);
    ASSERT_EQ(b.open(c), OpenStatus::kOk);
    EXPECT_NE(a.tx_port(), b.tx_port());
    if (!kernel_filter) {
      EXPECT_FALSE(a.kernel_echo_filter());
    }
    for (std::uint8_t i = 0; i < 100; ++i) ASSERT_EQ(a.send(make(0x201, i)), SendResult::kOk);
    for (std::uint8_t i = 0; i < 100; ++i) {
      CanFrame got;
      ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk) << int(i);
      ASSERT_TRUE(same_content(got, make(0x201, i))) << int(i);
    }
    CanFrame none;
    EXPECT_EQ(a.receive(none, 50 * kMs), ReceiveResult::kTimeout);  // a's own frames never come back
    // The kernel filter is best effort (an emulator such as qemu-user may refuse it): then user space drops.
    EXPECT_EQ(a.echoes_dropped(), a.kernel_echo_filter() ? 0U : 100U);
    EXPECT_EQ(a.counters().rx_ok, 0U);
    EXPECT_EQ(b.counters().rx_ok, 100U);
    EXPECT_EQ(a.counters().tx_ok, 100U);
    ASSERT_EQ(b.send(make(0x181, 7)), SendResult::kOk);
    ASSERT_EQ(a.receive(none, 1000 * kMs), ReceiveResult::kOk);
    EXPECT_TRUE(same_content(none, make(0x181, 7)));
  }
}

// The kernel filter drops only datagrams from our own address AND port: another sender on the same port but
// another address (127.0.0.2), and one on our address but another port, both get through.
TEST_F(UdpBusTest, KernelEchoFilterMatchesAddressAndPort) {
  UdpMulticastBus a;
  ASSERT_EQ(a.open(config()), OpenStatus::kOk);
  if (!a.kernel_echo_filter()) GTEST_SKIP() << "no SO_ATTACH_FILTER here";
  CanFrame f = make(0x181, 1);
  std::uint8_t wire[kTxSlotBytes];
  const std::size_t len = udp_wire::encode(f, 0.0, wire, sizeof wire);
  ASSERT_GT(len, 0U);
  const auto send_from = [&](const char* src, std::uint16_t port) {
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in me{};
    me.sin_family = AF_INET;
    me.sin_port = htons(port);
    inet_pton(AF_INET, src, &me.sin_addr);
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&me), sizeof me), 0) << src << ":" << port;
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(kUdpDefaultPort);
    inet_pton(AF_INET, "239.74.163.2", &to.sin_addr);
    ASSERT_EQ(sendto(fd, wire, len, 0, reinterpret_cast<sockaddr*>(&to), sizeof to), static_cast<ssize_t>(len));
    close(fd);
  };
  send_from("127.0.0.2", a.tx_port());  // same port, other address
  send_from("127.0.0.1", 0);            // same address (lo's), other (ephemeral) port
  CanFrame got;
  EXPECT_EQ(a.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_EQ(a.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, f));
  ASSERT_EQ(a.send(f), SendResult::kOk);  // our own: dropped in the kernel
  EXPECT_EQ(a.receive(got, 50 * kMs), ReceiveResult::kTimeout);
  EXPECT_EQ(a.echoes_dropped(), 0U);
}

// send_batch(): one call for many frames, in order, counted as that many sends; an invalid frame stops the
// batch there (kError, the frames before it sent, the ones after not tried).
TEST_F(UdpBusTest, SendBatchSendsInOrderAndStopsAtTheFirstFailure) {
  UdpMulticastBus a, b;
  ASSERT_EQ(a.open(config()), OpenStatus::kOk);
  ASSERT_EQ(b.open(config()), OpenStatus::kOk);
  std::vector<CanFrame> frames;
  for (std::uint8_t i = 0; i < 2 * kTxBatch + 3; ++i) frames.push_back(make(0x200 + i, i));  // > one sendmmsg
  std::size_t sent = 0;
  ASSERT_EQ(a.send_batch(frames, sent), SendResult::kOk);
  EXPECT_EQ(sent, frames.size());
  EXPECT_EQ(a.counters().tx_ok, frames.size());
  for (const CanFrame& want : frames) {
    CanFrame got;
    ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk);
    EXPECT_TRUE(same_content(got, want)) << got.id;
  }
  std::vector<CanFrame> with_bad = {make(0x100, 1), make(0x101, 2), make(0x102, 3)};
  with_bad[1].dlc = 9;  // invalid
  ASSERT_EQ(a.send_batch(with_bad, sent), SendResult::kError);
  EXPECT_EQ(sent, 1U);
  EXPECT_EQ(a.counters().tx_error, 1U);
  CanFrame got;
  ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x100U);
  EXPECT_EQ(b.receive(got, 50 * kMs), ReceiveResult::kTimeout);  // 0x102 was not tried
  ASSERT_EQ(a.send_batch({}, sent), SendResult::kOk);
  EXPECT_EQ(sent, 0U);
  a.close();
  EXPECT_EQ(a.send_batch(frames, sent), SendResult::kError);
  EXPECT_EQ(sent, 0U);
}

// A long wait (longer than one kernel wait slice) returns as soon as a frame comes, and a timeout longer
// than the slice is still honoured (lower bound only: timing is not tested against an upper bound).
TEST_F(UdpBusTest, LongWaitsReturnOnArrivalAndHonourTheTimeout) {
  UdpMulticastBus rx, tx;
  ASSERT_EQ(rx.open(config()), OpenStatus::kOk);
  ASSERT_EQ(tx.open(config()), OpenStatus::kOk);
  const auto now_ns = [] {
    timespec t{};
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1'000'000'000LL + t.tv_nsec;
  };
  CanFrame got;
  std::int64_t t0 = now_ns();
  EXPECT_EQ(rx.receive(got, kRxWaitSlice_ns + 20 * kMs), ReceiveResult::kTimeout);
  EXPECT_GE(now_ns() - t0, kRxWaitSlice_ns + 20 * kMs);
  std::thread sender([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    (void)tx.send(make(0x181, 9));
  });
  ASSERT_EQ(rx.receive(got, 10'000 * kMs), ReceiveResult::kOk);
  sender.join();
  EXPECT_TRUE(same_content(got, make(0x181, 9)));
}

// python-can's default channel: the IPv6 group ff15:7079:7468:6f6e:6465:6d6f:6d63:6173 (needs the local
// ff00::/8 route run_in_netns.sh adds; skipped without IPv6 multicast).
TEST_F(UdpBusTest, Ipv6DefaultGroupOfPythonCan) {
  BusStorage sa, sb;
  const OpenStatus st = open_bus("udp_multicast", sa);
  if (st == OpenStatus::kSocketError || st == OpenStatus::kJoinError || st == OpenStatus::kBindError) {
    GTEST_SKIP() << "no IPv6 multicast here: " << to_string(st);
  }
  ASSERT_EQ(st, OpenStatus::kOk);
  ASSERT_EQ(open_bus("udp:[ff15:7079:7468:6f6e:6465:6d6f:6d63:6173]:43113", sb), OpenStatus::kOk);
  auto& a = static_cast<UdpMulticastBus&>(*sa.bus());
  auto& b = static_cast<UdpMulticastBus&>(*sb.bus());
  EXPECT_EQ(a.family(), AF_INET6);
  for (std::uint8_t i = 0; i < 10; ++i) ASSERT_EQ(a.send(make(0x201, i)), SendResult::kOk);
  std::size_t sent = 0;
  const CanFrame back[] = {make(0x181, 1), make(0x182, 2)};
  ASSERT_EQ(b.send_batch(back, sent), SendResult::kOk);
  for (std::uint8_t i = 0; i < 10; ++i) {
    CanFrame got;
    ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk) << int(i);
    ASSERT_TRUE(same_content(got, make(0x201, i))) << int(i);
  }
  for (const CanFrame& want : back) {
    CanFrame got;
    ASSERT_EQ(a.receive(got, 1000 * kMs), ReceiveResult::kOk);
    EXPECT_TRUE(same_content(got, want));
  }
  CanFrame none;
  EXPECT_EQ(a.receive(none, 50 * kMs), ReceiveResult::kTimeout);  // own echoes dropped
  EXPECT_EQ(b.receive(none, 50 * kMs), ReceiveResult::kTimeout);
  EXPECT_EQ(a.echoes_dropped(), a.kernel_echo_filter() ? 0U : 10U);
}

// Malformed datagrams are counted in rx_rejected and reported as kRejected; the bus keeps working.
TEST_F(UdpBusTest, MalformedDatagramsAreRejectedAndCounted) {
  UdpMulticastBus rx, tx;
  ASSERT_EQ(rx.open(config()), OpenStatus::kOk);
  ASSERT_EQ(tx.open(config()), OpenStatus::kOk);
  send_raw({0x01, 0x02, 0x03});
  send_raw({0x81, 0xA3, 'd', 'l', 'c'});                        // truncated
  send_raw(std::vector<std::uint8_t>(5000, 0x90));              // larger than python-can's 4096-byte buffer: truncated
  send_raw(std::vector<std::uint8_t>(kRxSlotBytes + 1, 0x90));  // larger than our receive slot: truncated
  ASSERT_EQ(tx.send(make(0x300, 1)), SendResult::kOk);
  CanFrame got;
  EXPECT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kRejected);
  EXPECT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kRejected);
  EXPECT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kRejected);
  EXPECT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kRejected);
  ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, make(0x300, 1)));
  EXPECT_EQ(rx.counters().rx_rejected, 4U);
  EXPECT_EQ(rx.counters().rx_ok, 1U);
}

// The id filter drops ids not listed, silently: in the kernel (the socket filter reads the id where
// python-can's layout puts it), or with kernel_id_filter = false in receive() (counted in filtered()).
TEST_F(UdpBusTest, IdFilterKeepsOnlyListedIds) {
  static constexpr std::uint32_t kIds[] = {0x300, 0x301};
  for (const bool in_kernel : {true, false}) {
    SCOPED_TRACE(in_kernel ? "kernel id filter" : "user-space id filter");
    UdpMulticastConfig c = config();
    c.rx_ids = kIds;
    c.kernel_id_filter = in_kernel;
    UdpMulticastBus rx, tx;
    ASSERT_EQ(rx.open(c), OpenStatus::kOk);
    ASSERT_EQ(tx.open(config()), OpenStatus::kOk);
    if (in_kernel && !rx.kernel_id_filter()) GTEST_SKIP() << "no SO_ATTACH_FILTER here";
    EXPECT_EQ(rx.kernel_id_filter(), in_kernel);
    ASSERT_EQ(tx.send(make(0x201, 1)), SendResult::kOk);
    ASSERT_EQ(tx.send(make(0x301, 2)), SendResult::kOk);
    CanFrame got;
    ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);
    EXPECT_EQ(got.id, 0x301U);
    EXPECT_EQ(rx.filtered(), in_kernel ? 0U : 1U);
  }
}

// The kernel id filter drops only what it recognises as a standard, non-error data frame with an unlisted
// id (fixint, uint8 and uint16 ids); extended frames (rx_wrong_id_format), error frames, junk and short
// datagrams still reach receive(), which decodes, counts and filters them as without it.
TEST_F(UdpBusTest, KernelIdFilterDropsOnlyRecognisedForeignStandardFrames) {
  static constexpr std::uint32_t kIds[] = {0x001, 0x201};
  UdpMulticastConfig c = config();
  c.rx_ids = kIds;
  UdpMulticastBus rx, tx;
  ASSERT_EQ(rx.open(c), OpenStatus::kOk);
  ASSERT_EQ(tx.open(config()), OpenStatus::kOk);
  if (!rx.kernel_id_filter()) GTEST_SKIP() << "no SO_ATTACH_FILTER here";
  CanFrame ext = make(0x001, 3);
  ext.extended = true;  // python-can's Message() default: our EStop id in the wrong format
  CanFrame err = make(0x040, 4);
  err.error = true;
  CanFrame remote = make(0x7FE, 5);
  remote.rtr = true;
  const CanFrame frames[] = {make(0x002, 1), make(0x0FF, 2), make(0x7FF, 3), remote, ext, err, make(0x201, 6)};
  for (const CanFrame& f : frames) ASSERT_EQ(tx.send(f), SendResult::kOk);
  std::uint8_t wire[kTxSlotBytes];
  const std::size_t len = udp_wire::encode(make(0x300, 7), 0.0, wire, sizeof wire);
  ASSERT_GT(len, 60U);
  send_raw(std::vector<std::uint8_t>(wire, wire + 60));  // a foreign id, too short to judge: receive() rejects it
  CanFrame got;
  ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);  // 0x002, 0x0FF, 0x7FF, the remote frame: dropped
  EXPECT_TRUE(same_content(got, err));
  ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, make(0x201, 6)));
  EXPECT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kRejected);
  EXPECT_EQ(rx.receive(got, 50 * kMs), ReceiveResult::kTimeout);
  EXPECT_EQ(rx.counters().rx_wrong_id_format, 1U);  // the extended 0x001 reached receive()
  EXPECT_EQ(rx.filtered(), 1U);                     // ... and only it was filtered there
  EXPECT_EQ(rx.counters().rx_rejected, 1U);
  EXPECT_EQ(rx.counters().rx_ok, 2U);
}

// receive() honours its timeout, and frames carry a kernel (CLOCK_REALTIME) receive timestamp.
TEST_F(UdpBusTest, TimeoutAndKernelTimestamps) {
  UdpMulticastBus rx, tx;
  ASSERT_EQ(rx.open(config()), OpenStatus::kOk);
  ASSERT_EQ(tx.open(config()), OpenStatus::kOk);
  CanFrame got;
  timespec t0{};
  clock_gettime(CLOCK_MONOTONIC, &t0);
  EXPECT_EQ(rx.receive(got, 30 * kMs), ReceiveResult::kTimeout);
  timespec t1{};
  clock_gettime(CLOCK_MONOTONIC, &t1);
  EXPECT_GE((t1.tv_sec - t0.tv_sec) * 1'000'000'000LL + (t1.tv_nsec - t0.tv_nsec), 30 * kMs);
  EXPECT_EQ(rx.receive(got, 0), ReceiveResult::kTimeout);
  timespec before{};
  clock_gettime(CLOCK_REALTIME, &before);
  ASSERT_EQ(tx.send(make(0x80, 0)), SendResult::kOk);
  ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);
  timespec after{};
  clock_gettime(CLOCK_REALTIME, &after);
  if (!rx.kernel_timestamps()) {  // qemu-user refuses SO_TIMESTAMPNS: frames say "no timestamp"
    EXPECT_EQ(got.timestamp_ns, 0);
    GTEST_SKIP() << "the kernel (or emulator) gives no SO_TIMESTAMPNS receive timestamps here";
  }
  EXPECT_GE(got.timestamp_ns, before.tv_sec * 1'000'000'000LL + before.tv_nsec);
  EXPECT_LE(got.timestamp_ns, after.tv_sec * 1'000'000'000LL + after.tv_nsec);
}

// Different ports are different buses; the factory opens udp specs with and without a port.
TEST_F(UdpBusTest, PortsSeparateBusesAndTheFactoryOpensUdp) {
  BusStorage s1, s2, s3;
  ASSERT_EQ(open_bus("udp:239.74.163.2", s1), OpenStatus::kOk);
  ASSERT_EQ(open_bus("udp:239.74.163.2:43114", s2), OpenStatus::kOk);
  ASSERT_EQ(open_bus("udp:", s3), OpenStatus::kOk);
  EXPECT_EQ(s1.kind(), BusKind::kUdpMulticast);
  ASSERT_EQ(s2.bus()->send(make(0x202, 3)), SendResult::kOk);
  CanFrame got;
  EXPECT_EQ(s1.bus()->receive(got, 50 * kMs), ReceiveResult::kTimeout);
  ASSERT_EQ(s1.bus()->send(make(0x202, 4)), SendResult::kOk);
  ASSERT_EQ(s3.bus()->receive(got, 1000 * kMs), ReceiveResult::kOk);  // same default group and port
  EXPECT_TRUE(same_content(got, make(0x202, 4)));
}

// A burst with a concurrent reader arrives complete and in order; a flood never yields kError.
TEST_F(UdpBusTest, BurstArrivesInOrderAndFloodIsOnlyBackPressure) {
  UdpMulticastBus rx, tx;
  ASSERT_EQ(rx.open(config()), OpenStatus::kOk);
  ASSERT_EQ(tx.open(config()), OpenStatus::kOk);
  constexpr int kFrames = 5000;
  constexpr int kWindow = 64;
  std::atomic<int> received{0};
  std::atomic<bool> reader_done{false};
  std::atomic<bool> in_order{true};
  std::thread reader([&] {
    CanFrame got;
    int expected = 0;
    while (expected < kFrames) {
      const ReceiveResult r = rx.receive(got, 2000 * kMs);
      if (r != ReceiveResult::kOk) break;
      const int seq = got.data[0] | (got.data[1] << 8);
      if (seq != expected) in_order = false;
      expected = seq + 1;
      ++received;
    }
    reader_done = true;
  });
  for (int i = 0; i < kFrames; ++i) {
    CanFrame f = make(0x181, 0);
    f.data[0] = static_cast<std::uint8_t>(i & 0xFF);
    f.data[1] = static_cast<std::uint8_t>(i >> 8);
    SendResult r = tx.send(f);
    while (r == SendResult::kWouldBlock) r = tx.send(f);
    ASSERT_EQ(r, SendResult::kOk);
    // UDP has no flow control towards receivers: keep at most kWindow datagrams in flight so the reader's
    // socket queue cannot overflow on a loaded machine (the test is about order and completeness).
    while (i + 1 - received.load() > kWindow && !reader_done.load()) std::this_thread::yield();
  }
  reader.join();
  EXPECT_TRUE(in_order.load());
  EXPECT_EQ(received.load(), kFrames);
  // Flood without a reader: the kernel drops at the receiver; the sender sees only ok/would-block.
  for (int i = 0; i < 20000; ++i) {
    const SendResult r = tx.send(make(0x182, static_cast<std::uint8_t>(i)));
    ASSERT_NE(r, SendResult::kError) << i;
  }
  EXPECT_EQ(tx.counters().tx_error, 0U);
}

// Opening refuses non-multicast groups and double opens with values.
TEST_F(UdpBusTest, OpenErrorsAreValues) {
  UdpMulticastConfig c;
  EXPECT_EQ(parse_udp_channel("127.0.0.1", c), OpenStatus::kBadAddress);
  UdpMulticastBus b;
  c.group.s_addr = htonl(0x7F000001U);
  EXPECT_EQ(b.open(c), OpenStatus::kBadAddress);
  c.family = AF_INET6;  // group6 is ::, not ff00::/8
  EXPECT_EQ(b.open(c), OpenStatus::kBadAddress);
  ASSERT_EQ(b.open(config()), OpenStatus::kOk);
  EXPECT_EQ(b.open(config()), OpenStatus::kAlreadyOpen);
  b.close();
  CanFrame f;
  EXPECT_EQ(b.send(f), SendResult::kError);
  EXPECT_EQ(b.receive(f, 0), ReceiveResult::kError);
}
