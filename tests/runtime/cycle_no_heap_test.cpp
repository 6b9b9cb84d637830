// The firmware cycle and the lockstep/real-time loop body allocate nothing: malloc/calloc/realloc and
// operator new are counted (replaced for this test binary) while 2,000 cycles run with bus traffic.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "firmware/runtime/firmware_cycle.hpp"

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);

namespace {
std::atomic<long> g_allocs{0};
}

extern "C" void* malloc(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}

namespace wmr::runtime {
namespace {

namespace proto = hal::protocol;

// The allocation counter works (so the zero below means something).
TEST(CycleNoHeap, CounterSeesAllocations) {
  const long before = g_allocs.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GT(g_allocs.load(), before);
}

// 2,000 cycles with healthy traffic, pose gaps, an EStop/reset and malformed frames: no allocation.
TEST(CycleNoHeap, TwoThousandCyclesAllocateNothing) {
  static FirmwareCycle cycle(CycleConfig{});
  static std::array<hal::CanFrame, 16> in{};
  static std::array<hal::CanFrame, kMaxFramesOut> out{};
  const long before = g_allocs.load();
  for (std::uint64_t k = 0; k < 2000; ++k) {
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    std::size_t n = 0;
    (void)proto::encode(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}, in[n++]);
    (void)proto::encode(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}, in[n++]);
    if (k % 97 != 3) {
      (void)proto::encode(proto::PoseXY{50.0 - 0.01 * static_cast<double>(k), 20.0, c}, in[n++]);
      (void)proto::encode(proto::PoseHeading{-3.14, c, 100}, in[n++]);
    }
    (void)proto::encode(proto::MotorStatus{proto::Motor::kRight, 0, 0.0, 0, c}, in[n++]);
    (void)proto::encode(proto::MotorStatus{proto::Motor::kLeft, 0, 0.0, 0, c}, in[n++]);
    if (k == 500) (void)proto::encode(proto::EStop{proto::EStopReason::kTest}, in[n++]);
    if (k == 600) (void)proto::encode(proto::EStopReset{}, in[n++]);
    in[n] = in[0];
    in[n++].dlc = 3;  // malformed
    const std::size_t m = cycle.process(k, std::span<const hal::CanFrame>(in.data(), n), out);
    ASSERT_EQ(m, kMaxFramesOut);
  }
  EXPECT_EQ(g_allocs.load(), before);
  EXPECT_GT(cycle.counters().commands_enabled, 1000U);
  EXPECT_EQ(cycle.counters().decode.wrong_dlc, 2000U);
}

}  // namespace
}  // namespace wmr::runtime
