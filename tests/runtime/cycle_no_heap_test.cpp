// The firmware cycle and the lockstep/real-time loop body allocate nothing: malloc/calloc/realloc and
// operator new are counted (tests/support's replacement allocator) while 2,000 cycles run with bus traffic.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <thread>
#include <vector>

#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "hal/can/loopback_bus.hpp"
#include "tests/support/alloc_counter.hpp"

namespace {
long global_allocations() { return static_cast<long>(wmr::test_support::alloc_counts().allocations); }
long thread_allocations() { return static_cast<long>(wmr::test_support::this_thread_allocations()); }
}  // namespace

namespace wmr::runtime {
namespace {

namespace proto = hal::protocol;

// The allocation counter works (so the zero below means something).
TEST(CycleNoHeap, CounterSeesAllocations) {
  const long before = global_allocations();
  const long before_here = thread_allocations();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GT(global_allocations(), before);
  EXPECT_GT(thread_allocations(), before_here);
  long other = 0;
  std::thread([&other] {
    const long t0 = thread_allocations();
    static void* volatile sink = nullptr;  // volatile: the allocation cannot be optimised away
    sink = std::malloc(8);
    std::free(sink);
    other = thread_allocations() - t0;
  }).join();
  EXPECT_EQ(other, 1);  // counted in its own thread, not in this one
}

// 2,000 cycles with healthy traffic, pose gaps, an EStop/reset and malformed frames: no allocation.
TEST(CycleNoHeap, TwoThousandCyclesAllocateNothing) {
  static FirmwareCycle cycle(CycleConfig{});
  static std::array<hal::CanFrame, 16> in{};
  static std::array<hal::CanFrame, kMaxFramesOut> out{};
  static double applied_V[2] = {0.0, 0.0};  // a healthy driver applies the previous command
  const long before = global_allocations();
  for (std::uint64_t k = 0; k < 2000; ++k) {
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    std::size_t n = 0;
    (void)proto::encode(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}, in[n++]);
    (void)proto::encode(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}, in[n++]);
    if (k % 97 != 3) {
      (void)proto::encode(proto::PoseXY{50.0 - 0.01 * static_cast<double>(k), 20.0, c}, in[n++]);
      (void)proto::encode(proto::PoseHeading{-3.14, c, 100}, in[n++]);
    }
    (void)proto::encode(proto::MotorStatus{proto::Motor::kRight, 0, applied_V[0], 0, c}, in[n++]);
    (void)proto::encode(proto::MotorStatus{proto::Motor::kLeft, 0, applied_V[1], 0, c}, in[n++]);
    if (k == 500) (void)proto::encode(proto::EStop{proto::EStopReason::kTest}, in[n++]);
    proto::ResetChallenge rc;  // the reset answers the firmware's challenge
    if (k == 600 && cycle.reset_challenge(rc)) (void)proto::encode(proto::EStopReset{0, rc.nonce}, in[n++]);
    in[n] = in[0];
    in[n++].dlc = 3;  // malformed
    const std::size_t m = cycle.process(k, std::span<const hal::CanFrame>(in.data(), n), out);
    ASSERT_EQ(m, 4U);  // native: MotorCommand R, L + ControllerStatus + ControllerErrors
    for (int i = 0; i < 2; ++i) {
      proto::MotorCommand cmd;
      proto::DecodeCounters dc;
      applied_V[i] = proto::decode(out[static_cast<std::size_t>(i)], cmd, dc) == proto::CodecStatus::kOk &&
                             cmd.mode == proto::MotorMode::kVoltage
                         ? cmd.voltage_V
                         : 0.0;
    }
  }
  EXPECT_EQ(global_allocations(), before);
  EXPECT_GT(cycle.counters().commands_enabled, 1000U);
  EXPECT_EQ(cycle.counters().decode.wrong_dlc, 2000U);
}

// A partner that answers every Sync like the emulator (pose, both statuses; heartbeats every 5th).
void answer_syncs(hal::LoopbackBus& bus, std::uint64_t cycles) {
  std::uint64_t answered = 0;
  double applied_V[2] = {0.0, 0.0};  // the last command received, reported as applied
  hal::CanFrame f;
  while (answered < cycles) {
    if (bus.receive(f, 2'000'000'000) != hal::ReceiveResult::kOk) return;
    proto::MotorCommand cmd;
    proto::DecodeCounters dc;
    if (proto::decode(f, cmd, dc) == proto::CodecStatus::kOk) {
      applied_V[cmd.motor == proto::Motor::kRight ? 0 : 1] =
          cmd.mode == proto::MotorMode::kVoltage ? cmd.voltage_V : 0.0;
      continue;
    }
    if (f.id != proto::kIdSync) continue;
    const std::uint8_t c = f.data[0];
    hal::CanFrame o;
    if (answered % 5 == 0) {
      (void)proto::encode(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}, o);
      (void)bus.send(o);
      (void)proto::encode(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}, o);
      (void)bus.send(o);
    }
    (void)proto::encode(proto::PoseXY{50.0 - 0.001 * static_cast<double>(answered), 20.0, c}, o);
    (void)bus.send(o);
    (void)proto::encode(proto::PoseHeading{-3.14, c, 100}, o);
    (void)bus.send(o);
    (void)proto::encode(proto::MotorStatus{proto::Motor::kRight, 0, applied_V[0], 0, c}, o);
    (void)bus.send(o);
    (void)proto::encode(proto::MotorStatus{proto::Motor::kLeft, 0, applied_V[1], 0, c}, o);
    (void)bus.send(o);
    ++answered;
  }
}

// The whole lockstep loop (bus receive/send, cycle, statistics) allocates nothing in its thread.
TEST(CycleNoHeap, LockstepLoopAllocatesNothing) {
  static hal::LoopbackHub hub;
  static hal::LoopbackBus fw_bus(hub);
  static hal::LoopbackBus partner_bus(hub);
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  constexpr std::uint64_t kCycles = 1000;
  std::thread partner([&] { answer_syncs(partner_bus, kCycles); });
  LoopOptions lo;
  lo.mode = LoopMode::kLockstep;
  lo.cycles = kCycles;
  hal::SteadyClock clock;
  const long before = thread_allocations();
  const LoopResult r = run_loop(cycle, fw_bus, clock, lo, stats, nullptr, CycleObserver{});
  const long after = thread_allocations();
  partner.join();
  ASSERT_EQ(r, LoopResult::kDone);
  EXPECT_EQ(stats.cycles_run, kCycles);
  EXPECT_EQ(stats.lockstep_timeouts, 0U);
  EXPECT_GT(cycle.counters().commands_enabled, kCycles - 10);
  EXPECT_EQ(after, before);
}

}  // namespace
}  // namespace wmr::runtime
