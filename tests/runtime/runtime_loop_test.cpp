// The firmware loop with the loopback bus (label unit): lockstep against the emulator node in another
// thread gives exactly the in-process closed loop with the wire's quantisation; the real-time loop's
// overrun policy (skip and count) with a manual clock.
#include "firmware/runtime/runtime_loop.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <thread>
#include <vector>

#include "firmware/runtime/scenario_config.hpp"
#include "hal/can/loopback_bus.hpp"
#include "sim/closed_loop.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/scenario.hpp"
#include "tests/runtime/lockstep_emulator.hpp"

namespace wmr::runtime {
namespace {

namespace proto = hal::protocol;

struct Recorder {
  std::vector<CycleRecord> records;
  static void observe(void* ctx, const CycleRecord& r, const FirmwareCycle&, const CycleTiming&) {
    static_cast<Recorder*>(ctx)->records.push_back(r);
  }
};

// Firmware loop and emulator node over an in-process bus, lockstep, Scenario 1 for 20 s: every command
// the firmware sent equals the in-process loop's wire-quantised command, and the plant trajectories match.
// spin_ns: both sides' lockstep busy-poll (0: block at once); the results may not depend on it.
void lockstep_over_loopback_equals_in_process_loop(std::int64_t spin_ns) {
  constexpr std::uint64_t kSteps = 1000;
  const auto scenario = sim::find_scenario("s1");
  ASSERT_TRUE(scenario.has_value());

  hal::LoopbackHub hub;
  hal::LoopbackBus fw_bus(hub);
  hal::LoopbackBus emu_bus(hub);
  ASSERT_TRUE(fw_bus.is_open() && emu_bus.is_open());

  LockstepEmulator emu(emu_bus, *scenario, kSteps, spin_ns);
  const control::ControllerConfig& cc = emu.controller();

  CycleConfig cfg;
  ASSERT_TRUE(scenario_controller_config("s1", control::ControllerKind::kSofbc, 1.0, cfg.controller));
  // On the heap (large; a fresh cycle for each call).
  const auto cycle_ptr = std::make_unique<FirmwareCycle>(cfg);
  const auto stats_ptr = std::make_unique<LoopStats>();
  FirmwareCycle& cycle = *cycle_ptr;
  LoopStats& stats = *stats_ptr;
  LoopOptions lo;
  lo.mode = LoopMode::kLockstep;
  lo.cycles = kSteps;
  lo.lockstep_spin_ns = spin_ns;
  Recorder rec;
  hal::SteadyClock clock;
  const LoopResult r = run_loop(cycle, fw_bus, clock, lo, stats, nullptr, CycleObserver{&Recorder::observe, &rec});
  const int emu_rc = emu.join();
  ASSERT_EQ(r, LoopResult::kDone);
  ASSERT_EQ(emu_rc, 0);
  ASSERT_EQ(rec.records.size(), kSteps);
  EXPECT_EQ(stats.lockstep_timeouts, 0U);
  EXPECT_EQ(cycle.counters().decode.rejected(), 0U);

  // The in-process reference with the wire's quantisation.
  sim::Plant ref_plant(sim::PlantParams{}, sim::PlantOptions{}, scenario->initial_pose);
  control::TrackingController ref_ctrl(cc);
  sim::ClosedLoopOptions clo;
  clo.tf_s = static_cast<double>(kSteps) * 0.02;
  clo.wire_quantisation = true;
  const sim::ClosedLoopResult ref = sim::run_closed_loop(ref_plant, ref_ctrl, clo);
  ASSERT_EQ(ref.rows.size(), kSteps);
  ASSERT_EQ(emu.emulator().rows().size(), kSteps);
  for (std::size_t k = 0; k < kSteps; ++k) {
    const CycleRecord& c = rec.records[k];
    ASSERT_EQ(c.mode, proto::MotorMode::kVoltage) << "k " << k;
    ASSERT_EQ(c.meas.y_m, ref.rows[k].y_meas_m) << "k " << k;
    ASSERT_EQ(c.ctrl.u_V, ref.rows[k].u_a_V) << "k " << k;
    ASSERT_EQ(emu.emulator().rows()[k].u_as_V, ref.rows[k].u_as_V) << "k " << k;
    ASSERT_EQ(emu.emulator().rows()[k].q, ref.rows[k].q) << "k " << k;
  }
}

TEST(RuntimeLoop, LockstepOverLoopbackEqualsInProcessLoop) { lockstep_over_loopback_equals_in_process_loop(0); }

// The same with both sides polling 100 us before they block (wmr-firmware's and wmr-emulator's default).
TEST(RuntimeLoop, LockstepWithSpinEqualsInProcessLoop) { lockstep_over_loopback_equals_in_process_loop(100'000); }

// Real-time loop on a manual clock: a cycle that runs 2.5 periods long skips the two deadlines it
// overran (counted) and the cycle index jumps by them; nothing else is missed.
TEST(RuntimeLoop, RealtimeOverrunSkipsAndCounts) {
  hal::LoopbackHub hub;
  hal::LoopbackBus bus(hub);
  hal::ManualClock clock(1'000'000'000);
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  struct Ctx {
    hal::ManualClock* clock;
    std::vector<std::uint64_t> ks;
  } ctx{&clock, {}};
  auto obs = [](void* p, const CycleRecord& r, const FirmwareCycle&, const CycleTiming&) {
    auto* c = static_cast<Ctx*>(p);
    c->ks.push_back(r.k);
    c->clock->advance_ns(r.k == 3 ? 50'000'000 : 1'000'000);  // cycle 3 takes 50 ms, the others 1 ms
  };
  LoopOptions lo;
  lo.mode = LoopMode::kRealtime;
  lo.cycles = 10;
  const LoopResult r = run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{obs, &ctx});
  EXPECT_EQ(r, LoopResult::kDone);
  EXPECT_EQ(stats.missed_cycles, 2U);
  const std::vector<std::uint64_t> expected{0, 1, 2, 3, 6, 7, 8, 9};
  EXPECT_EQ(ctx.ks, expected);
  EXPECT_EQ(stats.cycles_run, 8U);
  // The manual clock wakes exactly at each deadline: no jitter, even across the skipped cycles.
  EXPECT_EQ(stats.period_jitter_ns.count(), 7U);
  EXPECT_EQ(stats.period_jitter_ns.max_ns(), 0);
  EXPECT_EQ(stats.wake_latency_ns.max_ns(), 0);
  EXPECT_EQ(stats.exec_ns.max_ns(), 0);  // the observer's "work" runs after the timed part
  // Without a partner nothing may be driven, and each cycle sent Sync + 2 commands + 2 telemetry frames.
  EXPECT_EQ(cycle.counters().commands_enabled, 0U);
}

// The loop reports a bus-off bus to the cycle: the supervisor's reason is bus_off.
TEST(RuntimeLoop, BusOffReachesTheSupervisor) {
  hal::LoopbackHub hub;
  hal::LoopbackBus bus(hub);
  bus.inject_state(hal::BusState::kBusOff);
  hal::ManualClock clock(0);
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  LoopOptions lo;
  lo.mode = LoopMode::kRealtime;
  lo.cycles = 3;
  EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{}), LoopResult::kDone);
  EXPECT_NE(cycle.last().decision.active & supervisor::reason_bit(supervisor::FaultReason::kBusOff), 0U);
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kBusOff);
  EXPECT_GT(stats.tx_errors, 0U);  // sends fail while bus-off
}

// A lockstep firmware without an emulator gives up after the startup timeout instead of hanging.
TEST(RuntimeLoop, LockstepStartupTimeout) {
  hal::LoopbackHub hub;
  hal::LoopbackBus bus(hub);
  hal::SteadyClock clock;
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  LoopOptions lo;
  lo.mode = LoopMode::kLockstep;
  lo.cycles = 5;
  lo.startup_timeout_ns = 300'000'000;
  lo.startup_retry_ns = 100'000'000;
  EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{}), LoopResult::kStartupTimeout);
  EXPECT_EQ(stats.cycles_run, 0U);
}

// What a stopped or descheduled process sees of the time: every reading step_ns after the previous one.
class StallingClock final : public hal::Clock {
 public:
  explicit StallingClock(std::int64_t step_ns) : step_ns_(step_ns) {}
  [[nodiscard]] std::int64_t now_ns() const override { return t_ns_ += step_ns_; }
  void sleep_until(std::int64_t deadline_ns) override {
    if (t_ns_ < deadline_ns) t_ns_ = deadline_ns;
  }

 private:
  std::int64_t step_ns_;
  mutable std::int64_t t_ns_ = 0;
};

// The native drivers' answer to a Sync with this counter (both MotorStatus frames), sent by the plant.
void queue_answer(hal::LoopbackBus& plant, std::uint8_t counter) {
  for (const proto::Motor m : {proto::Motor::kRight, proto::Motor::kLeft}) {
    hal::CanFrame f;
    ASSERT_EQ(proto::encode(proto::MotorStatus{m, 0, 0.0, 0, counter}, f), proto::CodecStatus::kOk);
    ASSERT_EQ(plant.send(f), hal::SendResult::kOk);
  }
}

constexpr std::int64_t kStall_ns = 2'000'000'000;  // each clock reading: 2 s later
constexpr std::int64_t kWait_ns = 1'000'000'000;   // start-up and lockstep timeouts: 1 s

LoopOptions stalled_lockstep_options(std::uint64_t cycles) {
  LoopOptions lo;
  lo.mode = LoopMode::kLockstep;
  lo.cycles = cycles;
  lo.startup_timeout_ns = kWait_ns;
  lo.lockstep_timeout_ns = kWait_ns;
  lo.lockstep_spin_ns = 0;
  return lo;
}

// Lockstep: a firmware that looks at the bus only after its deadline has passed (stopped, descheduled)
// takes the answers that are already queued: the plant answered, so no timeout and every cycle runs.
TEST(RuntimeLoop, LockstepAnswerQueuedBeforeALateLookIsNoTimeout) {
  hal::LoopbackHub hub;
  hal::LoopbackBus bus(hub);
  hal::LoopbackBus plant(hub);
  for (std::uint64_t k = 0; k < 3; ++k) queue_answer(plant, static_cast<std::uint8_t>(k));
  StallingClock clock(kStall_ns);  // every wait starts past its deadline
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  EXPECT_EQ(run_loop(cycle, bus, clock, stalled_lockstep_options(3), stats, nullptr, CycleObserver{}),
            LoopResult::kDone);
  EXPECT_EQ(stats.cycles_run, 3U);
  EXPECT_EQ(stats.lockstep_timeouts, 0U);
}

// ... but only what answers this cycle completes it, and the late look is bounded: with frames of other
// cycles queued (a stale or foreign plant), the cycles without an answer still time out and, after
// max_lockstep_timeouts in a row, the plant is lost.
TEST(RuntimeLoop, LockstepLateLookWithoutTheAnswerStillTimesOut) {
  hal::LoopbackHub hub;
  hal::LoopbackBus bus(hub);
  hal::LoopbackBus plant(hub);
  queue_answer(plant, 0);
  for (std::uint8_t c = 100; c < 200; ++c) queue_answer(plant, c);  // 200 frames, none of cycle 1 or 2
  StallingClock clock(kStall_ns);
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  LoopOptions lo = stalled_lockstep_options(5);
  lo.max_lockstep_timeouts = 2;
  EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{}), LoopResult::kPlantLost);
  EXPECT_EQ(stats.cycles_run, 3U);  // cycle 0 answered, cycles 1 and 2 timed out
  EXPECT_EQ(stats.lockstep_timeouts, 2U);
}

}  // namespace
}  // namespace wmr::runtime
