// SocketCanBus on a real vcan0 (and vcan1 if present). Run inside a guest with vcan (tests/vcan registers it
// as vcan.socketcan_vcan) or natively where vcan0 exists; every test skips cleanly when vcan0 (or AF_CAN)
// is missing. Linked statically (-static) so it runs in a minimal guest. Not registered with
// gtest_discover_tests: it must not run on a host without vcan as if it had passed.
#include <gtest/gtest.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <ctime>
#include <thread>

#include "hal/can/bus_factory.hpp"
#include "hal/can/socketcan_bus.hpp"

using namespace wmr::hal;

namespace {

constexpr std::int64_t kMs = 1'000'000;

bool iface_exists(const char* name) {
  const int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, name, IFNAMSIZ - 1);
  const bool ok = ioctl(fd, SIOCGIFINDEX, &ifr) == 0;
  close(fd);
  return ok;
}

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return ts.tv_sec * 1'000'000'000LL + ts.tv_nsec;
}

CanFrame make(std::uint32_t id, std::uint8_t b0, std::uint8_t dlc = 8) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  for (std::uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<std::uint8_t>(b0 + i);
  return f;
}

// A raw socket outside SocketCanBus, to inject frames SocketCanBus refuses to send (error frames).
class RawInjector {
 public:
  explicit RawInjector(const char* iface) {
    fd_ = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, iface, IFNAMSIZ - 1);
    if (fd_ < 0 || ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) return;
    sockaddr_can a{};
    a.can_family = AF_CAN;
    a.can_ifindex = ifr.ifr_ifindex;
    ok_ = bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~RawInjector() {
    if (fd_ >= 0) close(fd_);
  }
  bool send(const can_frame& f) { return ok_ && write(fd_, &f, sizeof f) == static_cast<ssize_t>(sizeof f); }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

can_frame error_frame(canid_t cls, std::uint8_t ctrl = 0) {
  can_frame e{};
  e.can_id = CAN_ERR_FLAG | cls;
  e.len = CAN_ERR_DLC;
  e.data[1] = ctrl;
  return e;
}

class SocketCanVcan : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!iface_exists("vcan0")) GTEST_SKIP() << "vcan0 not found (or no AF_CAN): run in the vcan guest";
  }
  static SocketCanConfig cfg(std::span<const std::uint32_t> ids = {}) {
    SocketCanConfig c;
    c.iface = "vcan0";
    c.rx_ids = ids;
    return c;
  }
  static void drain(SocketCanBus& b) {
    CanFrame f;
    while (b.receive(f, 0) != ReceiveResult::kTimeout) {
    }
  }
};

}  // namespace

// Two sockets on vcan0 exchange frames; a sender never receives its own frames.
TEST_F(SocketCanVcan, SendReceiveBetweenTwoSockets) {
  SocketCanBus a, b;
  ASSERT_EQ(a.open(cfg()), OpenStatus::kOk);
  ASSERT_EQ(b.open(cfg()), OpenStatus::kOk);
  ASSERT_EQ(a.send(make(0x201, 1, 4)), SendResult::kOk);
  CanFrame got;
  ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, make(0x201, 1, 4)));
  EXPECT_EQ(a.receive(got, 20 * kMs), ReceiveResult::kTimeout);
  CanFrame ext = make(0x1ABCDEF0, 9, 8);
  ext.extended = true;
  ASSERT_EQ(b.send(ext), SendResult::kOk);
  ASSERT_EQ(a.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(same_content(got, ext));
  CanFrame rtr = make(0x300, 0, 2);
  rtr.rtr = true;
  rtr.data = {};
  ASSERT_EQ(a.send(rtr), SendResult::kOk);
  ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(got.rtr);
  EXPECT_EQ(got.dlc, 2);
  EXPECT_EQ(a.counters().tx_ok, 2U);
  EXPECT_EQ(b.counters().rx_ok, 2U);
}

// Kernel filters pass only the listed standard data-frame ids (not other ids, extended or RTR variants).
TEST_F(SocketCanVcan, KernelFiltersPassOnlyOurIds) {
  static constexpr std::uint32_t kIds[] = {0x181, 0x300};
  SocketCanBus tx, rx;
  ASSERT_EQ(tx.open(cfg()), OpenStatus::kOk);
  ASSERT_EQ(rx.open(cfg(kIds)), OpenStatus::kOk);
  CanFrame ext = make(0x300, 0);
  ext.extended = true;
  CanFrame rtr = make(0x181, 0, 0);
  rtr.rtr = true;
  ASSERT_EQ(tx.send(make(0x201, 1)), SendResult::kOk);
  ASSERT_EQ(tx.send(ext), SendResult::kOk);
  ASSERT_EQ(tx.send(rtr), SendResult::kOk);
  ASSERT_EQ(tx.send(make(0x181, 2)), SendResult::kOk);
  ASSERT_EQ(tx.send(make(0x301, 3)), SendResult::kOk);
  ASSERT_EQ(tx.send(make(0x300, 4)), SendResult::kOk);
  CanFrame got;
  ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x181U);
  EXPECT_EQ(got.data[0], 2);
  ASSERT_EQ(rx.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x300U);
  EXPECT_FALSE(got.extended);
  EXPECT_EQ(rx.receive(got, 50 * kMs), ReceiveResult::kTimeout);
  EXPECT_EQ(rx.counters().rx_ok, 2U);
}

// Error frames (injected through a raw socket) drive the state: bus-off counted, restart -> active,
// controller passive/warning; consumed by default, delivered with the error flag on request.
TEST_F(SocketCanVcan, ErrorFramesDriveStateAndCounters) {
  SocketCanBus bus;
  ASSERT_EQ(bus.open(cfg()), OpenStatus::kOk);
  SocketCanConfig deliver = cfg();
  deliver.deliver_error_frames = true;
  SocketCanBus seer;
  ASSERT_EQ(seer.open(deliver), OpenStatus::kOk);
  RawInjector inj("vcan0");
  if (!inj.send(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING))) {
    GTEST_SKIP() << "this kernel refuses error frames written to a raw socket: cannot inject";
  }
  ASSERT_TRUE(inj.send(error_frame(CAN_ERR_BUSOFF)));
  can_frame data{};
  data.can_id = 0x181;
  data.len = 1;
  data.data[0] = 5;
  ASSERT_TRUE(inj.send(data));
  CanFrame got;
  // bus: both error frames are consumed, the data frame is returned.
  ASSERT_EQ(bus.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x181U);
  EXPECT_EQ(bus.state(), BusState::kBusOff);
  EXPECT_EQ(bus.counters().error_frames, 2U);
  EXPECT_EQ(bus.counters().bus_off_events, 1U);
  // seer: error frames are handed over.
  ASSERT_EQ(seer.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(got.error);
  EXPECT_EQ(got.id & CAN_ERR_CRTL, CAN_ERR_CRTL);
  EXPECT_EQ(seer.state(), BusState::kWarning);
  ASSERT_EQ(seer.receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_TRUE(got.error);
  EXPECT_EQ(seer.state(), BusState::kBusOff);
  // Restart, then passive.
  ASSERT_TRUE(inj.send(error_frame(CAN_ERR_RESTARTED)));
  ASSERT_TRUE(inj.send(error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE)));
  EXPECT_EQ(bus.receive(got, 100 * kMs), ReceiveResult::kTimeout);  // consumes both, no data frame
  EXPECT_EQ(bus.state(), BusState::kPassive);
  EXPECT_EQ(bus.counters().error_frames, 4U);
  EXPECT_EQ(bus.counters().bus_off_events, 1U);
}

// Non-blocking back-pressure: a flood (small send buffer, a receiver that does not read) gives only kOk or
// kWouldBlock, never kError. vcan itself never pushes back (it frees each frame at once; on a real
// controller the qdisc fills and ENOBUFS -> kWouldBlock, mapped and unit-tested in socketcan_logic_test),
// so the full queue is the receiver's: its kernel drops are counted (SO_RXQ_OVFL), not an error.
TEST_F(SocketCanVcan, FloodIsNeverAnErrorAndReceiverDropsAreCounted) {
  SocketCanConfig c = cfg();
  c.sndbuf_bytes = 1024;  // the kernel rounds up to its minimum
  SocketCanBus tx;
  ASSERT_EQ(tx.open(c), OpenStatus::kOk);
  SocketCanConfig small = cfg();
  small.rcvbuf_bytes = 1024;
  SocketCanBus slow;
  ASSERT_EQ(slow.open(small), OpenStatus::kOk);
  constexpr int kFlood = 100000;
  std::uint64_t ok = 0;
  std::uint64_t blocked = 0;
  for (int i = 0; i < kFlood; ++i) {
    const SendResult r = tx.send(make(0x201, static_cast<std::uint8_t>(i)));
    ASSERT_NE(r, SendResult::kError) << "send " << i;
    (r == SendResult::kOk ? ok : blocked)++;
  }
  std::printf("flood: %llu ok, %llu would-block\n", static_cast<unsigned long long>(ok),
              static_cast<unsigned long long>(blocked));
  EXPECT_EQ(tx.counters().tx_error, 0U);
  EXPECT_EQ(tx.counters().tx_would_block, blocked);
  EXPECT_EQ(ok + blocked, static_cast<std::uint64_t>(kFlood));
  EXPECT_GT(ok, 0U);
  CanFrame got;
  std::uint64_t read = 0;
  while (slow.receive(got, 0) == ReceiveResult::kOk) ++read;
  // The kernel stamps each queued frame with the drop count at enqueue time: one more frame, sent after
  // the queue was drained, carries the total.
  ASSERT_EQ(tx.send(make(0x202, 0)), SendResult::kOk);
  ++ok;
  ASSERT_EQ(slow.receive(got, 1000 * 1000000LL), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x202U);
  ++read;
  std::printf("slow receiver: read %llu, kernel dropped %u\n", static_cast<unsigned long long>(read),
              slow.kernel_drops());
  EXPECT_GT(read, 0U);
  EXPECT_LT(read, ok);
  EXPECT_EQ(read + slow.kernel_drops(), ok);  // every frame sent was either queued or counted as dropped
}

// Received frames carry the kernel receive time (CLOCK_REALTIME) between send and receive.
TEST_F(SocketCanVcan, KernelTimestamps) {
  SocketCanBus a, b;
  ASSERT_EQ(a.open(cfg()), OpenStatus::kOk);
  ASSERT_EQ(b.open(cfg()), OpenStatus::kOk);
  const std::int64_t before = realtime_ns();
  ASSERT_EQ(a.send(make(0x80, 0, 1)), SendResult::kOk);
  CanFrame got;
  ASSERT_EQ(b.receive(got, 1000 * kMs), ReceiveResult::kOk);
  const std::int64_t after = realtime_ns();
  EXPECT_GE(got.timestamp_ns, before);
  EXPECT_LE(got.timestamp_ns, after);
}

// 10000 frames arrive complete and in order at a concurrent reader (sender retries on would-block).
TEST_F(SocketCanVcan, TenThousandFramesInOrder) {
  SocketCanBus a, b;
  ASSERT_EQ(a.open(cfg()), OpenStatus::kOk);
  ASSERT_EQ(b.open(cfg()), OpenStatus::kOk);
  constexpr int kFrames = 10000;
  constexpr int kWindow = 64;
  std::atomic<int> received{0};
  std::atomic<bool> reader_done{false};
  std::atomic<int> out_of_order{0};
  std::thread reader([&] {
    CanFrame f;
    int expected = 0;
    while (expected < kFrames && b.receive(f, 2000 * kMs) == ReceiveResult::kOk) {
      const int seq = f.data[0] | (f.data[1] << 8);
      if (seq != expected) ++out_of_order;
      expected = seq + 1;
      ++received;
    }
    reader_done = true;
  });
  for (int i = 0; i < kFrames; ++i) {
    CanFrame f = make(0x182, 0, 2);
    f.data[0] = static_cast<std::uint8_t>(i & 0xFF);
    f.data[1] = static_cast<std::uint8_t>(i >> 8);
    SendResult r = a.send(f);
    while (r == SendResult::kWouldBlock) {
      std::this_thread::yield();
      r = a.send(f);
    }
    ASSERT_EQ(r, SendResult::kOk) << i;
    // vcan has no flow control towards receivers: keep at most kWindow frames in flight so the reader's
    // socket queue never overflows (the test is about order and completeness, not buffer sizes).
    while (i + 1 - received.load() > kWindow && !reader_done.load()) std::this_thread::yield();
  }
  reader.join();
  EXPECT_EQ(received.load(), kFrames);
  EXPECT_EQ(out_of_order.load(), 0);
  EXPECT_EQ(b.kernel_drops(), 0U);
}

// The factory opens "socketcan:vcan0" with kernel filters from the options; vcan1 is a separate bus.
TEST_F(SocketCanVcan, FactoryAndInterfaceIsolation) {
  static constexpr std::uint32_t kIds[] = {0x300};
  BusStorage s0, s1;
  BusOptions opt;
  opt.rx_ids = kIds;
  ASSERT_EQ(open_bus("socketcan:vcan0", s0, opt), OpenStatus::kOk);
  EXPECT_EQ(s0.kind(), BusKind::kSocketCan);
  BusStorage bad;
  EXPECT_EQ(open_bus("socketcan:wmrnone9", bad), OpenStatus::kNoSuchInterface);
  SocketCanBus tx;
  ASSERT_EQ(tx.open(cfg()), OpenStatus::kOk);
  ASSERT_EQ(tx.send(make(0x300, 1)), SendResult::kOk);
  CanFrame got;
  ASSERT_EQ(s0.bus()->receive(got, 1000 * kMs), ReceiveResult::kOk);
  EXPECT_EQ(got.id, 0x300U);
  if (!iface_exists("vcan1")) return;
  ASSERT_EQ(open_bus("socketcan:vcan1", s1, opt), OpenStatus::kOk);
  ASSERT_EQ(tx.send(make(0x300, 2)), SendResult::kOk);
  EXPECT_EQ(s1.bus()->receive(got, 50 * kMs), ReceiveResult::kTimeout);
}
