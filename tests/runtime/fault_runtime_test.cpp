// Safety under faults (issue 10; labels unit, fault): freshness by the DATA's age (receive timestamps,
// lockstep counters), pose plausibility, the plant lost in lockstep, the receive ring under a flood,
// the final mode-off commands on every way out of the loop, and the CSV log's flushing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "firmware/runtime/cycle_log.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "firmware/runtime/scenario_config.hpp"
#include "hal/can/loopback_bus.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/scenario.hpp"
#include "tests/runtime/lockstep_emulator.hpp"

namespace wmr::runtime {
namespace {

namespace proto = hal::protocol;
using hal::CanFrame;
using supervisor::FaultReason;

constexpr std::int64_t kPeriod_ns = 20'000'000;

CanFrame enc(const auto& msg, std::int64_t ts_ns = 0) {
  CanFrame f;
  EXPECT_EQ(proto::encode(msg, f), proto::CodecStatus::kOk);
  f.timestamp_ns = ts_ns;
  return f;
}

struct Pose {
  double x0_m = 1.0;
  double y0_m = 2.0;
  double phi_rad = 0.3;
};

// What the firmware commanded last (set by run()): a healthy driver's MotorStatus of cycle k reports the
// command of cycle k-1 as its applied voltage (the firmware's applied-voltage check, FaultReason 13).
double g_applied_V[2] = {0.0, 0.0};

// The frames of one healthy emulator answer; the pose carries counter pose_c and timestamp pose_ts.
std::vector<CanFrame> answer(std::uint64_t k, std::uint8_t pose_c, const Pose& p = {}, std::int64_t ts_ns = 0,
                             std::int64_t pose_ts_ns = 0) {
  const auto c = static_cast<std::uint8_t>(k & 0xFFU);
  return {enc(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}, ts_ns),
          enc(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}, ts_ns),
          enc(proto::PoseXY{p.x0_m, p.y0_m, pose_c}, pose_ts_ns),
          enc(proto::PoseHeading{p.phi_rad, pose_c, 100}, pose_ts_ns),
          enc(proto::MotorStatus{proto::Motor::kRight, 0, g_applied_V[0], 0, c}, ts_ns),
          enc(proto::MotorStatus{proto::Motor::kLeft, 0, g_applied_V[1], 0, c}, ts_ns)};
}

struct Out {
  std::array<CanFrame, kMaxFramesOut> frames{};
  std::size_t n = 0;
  proto::MotorCommand right{};
  proto::MotorCommand left{};
  proto::ControllerStatus status{};
};

Out run(FirmwareCycle& cycle, std::uint64_t k, const std::vector<CanFrame>& in, std::int64_t rx_now_ns = 0) {
  Out o;
  o.n = cycle.process(k, in, o.frames, rx_now_ns);
  proto::DecodeCounters dc;
  EXPECT_EQ(o.n, 4U);
  EXPECT_EQ(proto::decode(o.frames[0], o.right, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(proto::decode(o.frames[1], o.left, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(proto::decode(o.frames[2], o.status, dc), proto::CodecStatus::kOk);
  g_applied_V[0] = o.right.voltage_V;
  g_applied_V[1] = o.left.voltage_V;
  return o;
}

bool driving(const Out& o) {
  return o.right.mode == proto::MotorMode::kVoltage && o.left.mode == proto::MotorMode::kVoltage;
}
bool stopped(const Out& o) {
  return o.right.mode == proto::MotorMode::kOff && o.left.mode == proto::MotorMode::kOff && o.right.voltage_V == 0.0 &&
         o.left.voltage_V == 0.0;
}

// ---- freshness by the data's age -------------------------------------------------------------------

// Real time: from cycle 10 on every pose arrives 400 ms (20 cycles) late (the flood backlog of the
// issue, where the firmware drove in RUN on such poses for 108 cycles). The late samples are older than
// the pose held, so they are ignored; the held pose ages: driving on it at ages 1 and 2, pose_stale from
// the 3rd cycle on.
TEST(DataAge, LateReceiveTimestampsAreStaleWithinTheLimit) {
  FirmwareCycle cycle(CycleConfig{});
  const std::int64_t t0 = 1'700'000'000'000'000'000;  // a CLOCK_REALTIME-like value
  for (std::uint64_t k = 0; k < 20; ++k) {
    const std::int64_t now = t0 + static_cast<std::int64_t>(k) * kPeriod_ns;
    const std::int64_t pose_ts = now - (k < 10 ? 5'000'000 : 20 * kPeriod_ns + 5'000'000);
    const Out o = run(cycle, k, answer(k, static_cast<std::uint8_t>(k), {}, now - 1'000'000, pose_ts), now);
    if (k >= 1 && k < 12) {
      ASSERT_TRUE(driving(o)) << "k " << k;
      ASSERT_EQ(cycle.last().pose_age_cycles, k < 10 ? 0U : static_cast<std::uint32_t>(k - 9)) << "k " << k;
    } else if (k >= 12) {
      ASSERT_TRUE(stopped(o)) << "k " << k;
      ASSERT_EQ(o.status.reason, proto::FaultReasonWire::kPoseStale) << "k " << k;
      ASSERT_FALSE(cycle.last().stepped) << "k " << k;
    }
  }
  EXPECT_EQ(cycle.counters().pose_out_of_order, 10U);
}

// The first pose ever is already 20 cycles old: stale in the very cycle it is read in.
TEST(DataAge, OldOnArrivalIsStaleAtOnce) {
  FirmwareCycle cycle(CycleConfig{});
  const std::int64_t now = 1'000'000'000'000;
  const Out o = run(cycle, 5, answer(5, 5, {}, now - 1'000'000, now - 20 * kPeriod_ns), now);
  EXPECT_TRUE(stopped(o));
  EXPECT_EQ(o.status.reason, proto::FaultReasonWire::kPoseStale);
  EXPECT_EQ(cycle.last().pose_age_cycles, 20U);
  EXPECT_EQ(cycle.counters().pose_stale_on_arrival, 1U);
  EXPECT_FALSE(cycle.last().stepped);
}

// Without rx_now (replay) the timestamps are ignored: the same frames drive.
TEST(DataAge, ReplayIgnoresTimestamps) {
  FirmwareCycle cycle(CycleConfig{});
  for (std::uint64_t k = 0; k < 5; ++k) {
    const Out o = run(cycle, k, answer(k, static_cast<std::uint8_t>(k), {}, 1, 1), 0);
    EXPECT_TRUE(k == 0 || driving(o));
  }
}

// Lockstep: the pose counter is k mod 256, so a pose with counter k - 20 is 20 cycles old (deterministic,
// no clock); with counters_track_k off the same frames would be taken as fresh.
TEST(DataAge, LockstepCounterAge) {
  CycleConfig cfg;
  cfg.counters_track_k = true;
  FirmwareCycle cycle(cfg);
  for (std::uint64_t k = 0; k < 300; ++k) {  // across the 8-bit wrap
    const Out o = run(cycle, k, answer(k, static_cast<std::uint8_t>(k)));
    ASSERT_TRUE(k == 0 || driving(o)) << "k " << k;
    ASSERT_EQ(cycle.last().pose_age_cycles, 0U);
  }
  const Out o = run(cycle, 300, answer(300, static_cast<std::uint8_t>(300 - 20)));
  // Older than the pose held: ignored, by the E2E receiver (counter out of sequence) or by the data age.
  EXPECT_EQ(cycle.counters().pose_out_of_order + cycle.counters().e2e_pose_xy.rejected(), 1U);
  EXPECT_EQ(cycle.last().pose_age_cycles, 1U);  // the held pose (k 299) is 1 cycle old
  EXPECT_TRUE(driving(o));
  // A backlog: from k 20 on every pose is 20 cycles old (older than the held one, ignored): the held pose
  // of k 19 drives at ages 1 and 2, then stops (3-cycle limit), never driven on the old data. The reason is
  // pose_stale, or e2e_failure once the out-of-sequence counters have failed the E2E check 3 times in a row.
  CycleConfig cfg2;
  cfg2.counters_track_k = true;
  FirmwareCycle c2(cfg2);
  for (std::uint64_t k = 0; k < 40; ++k) {
    const std::uint8_t pc = static_cast<std::uint8_t>(k < 20 ? k : k - 20);
    const Out o2 = run(c2, k, answer(k, pc));
    if (k >= 20 && k < 22) {
      ASSERT_TRUE(driving(o2)) << "k " << k;
    } else if (k >= 22) {
      ASSERT_TRUE(stopped(o2)) << "k " << k;
      ASSERT_TRUE(o2.status.reason == proto::FaultReasonWire::kPoseStale ||
                  o2.status.reason == proto::FaultReasonWire::kE2EFailure)
          << "k " << k << " reason " << static_cast<unsigned>(o2.status.reason);
      ASSERT_FALSE(c2.last().stepped) << "k " << k;
    }
  }
}

// MotorStatus data age counts too (real time): a status 100 ms old is stale.
TEST(DataAge, OldStatusIsStale) {
  FirmwareCycle cycle(CycleConfig{});
  const std::int64_t t0 = 1'000'000'000'000;
  for (std::uint64_t k = 0; k < 3; ++k) {
    const std::int64_t now = t0 + static_cast<std::int64_t>(k) * kPeriod_ns;
    (void)run(cycle, k, answer(k, static_cast<std::uint8_t>(k), {}, now - 1'000'000, now - 1'000'000), now);
  }
  const std::int64_t now = t0 + 3 * kPeriod_ns;
  const Out o = run(cycle, 3, answer(3, 3, {}, now - 5 * kPeriod_ns, now - 1'000'000), now);
  EXPECT_TRUE(stopped(o));
  EXPECT_EQ(o.status.reason, proto::FaultReasonWire::kDriverStatusMissing);
}

// ---- pose plausibility ----------------------------------------------------------------------------

// A spoofed jump of 800 m (the PoseXY range is +-838 m) is rejected and counted; three in a row are a pose_implausible fault
// (wire value 11); the robot's own continuous pose clears it.
TEST(PosePlausibility, KilometreJumpsFault) {
  FirmwareCycle cycle(CycleConfig{});
  for (std::uint64_t k = 0; k < 5; ++k) (void)run(cycle, k, answer(k, static_cast<std::uint8_t>(k)));
  ASSERT_TRUE(driving(run(cycle, 5, answer(5, 5))));
  const Pose spoof{801.0, 2.0, 0.3};
  Out o = run(cycle, 6, answer(6, 6, spoof));
  EXPECT_EQ(cycle.counters().pose_implausible, 1U);
  EXPECT_TRUE(driving(o));  // one rejected pose: the held pose (1 cycle old) still drives
  o = run(cycle, 7, answer(7, 7, spoof));
  EXPECT_TRUE(driving(o));
  o = run(cycle, 8, answer(8, 8, spoof));
  EXPECT_TRUE(stopped(o));
  EXPECT_EQ(o.status.reason, proto::FaultReasonWire::kPoseImplausible);
  EXPECT_EQ(static_cast<unsigned>(o.status.reason), 11U);
  EXPECT_EQ(cycle.counters().pose_implausible, 3U);
  // The held pose was never replaced by the spoof.
  EXPECT_NEAR(cycle.last().meas.y_m(0), 1.0 + 0.15 * std::cos(0.3), 1e-3);
  o = run(cycle, 9, answer(9, 9));
  EXPECT_TRUE(driving(o));
  EXPECT_EQ(o.status.reason, proto::FaultReasonWire::kNone);
}

// Heading spoofs too: a 3 rad turn within one cycle is impossible (8.3 rad/s max at 24 V).
TEST(PosePlausibility, HeadingJumpRejected) {
  FirmwareCycle cycle(CycleConfig{});
  (void)run(cycle, 0, answer(0, 0));
  (void)run(cycle, 1, answer(1, 1, Pose{1.0, 2.0, 0.3 + 3.0}));
  EXPECT_EQ(cycle.counters().pose_implausible, 1U);
  // Over 1 s the same turn is possible.
  for (std::uint64_t k = 2; k < 52; ++k) (void)run(cycle, k, {});
  (void)run(cycle, 52, answer(52, 52, Pose{1.0, 2.0, 0.3 + 3.0}));
  EXPECT_EQ(cycle.counters().pose_implausible, 1U);
}

// Ages are whole cycles: two real samples one period apart may get the same data cycle index (a late
// drain). A fast robot (60 mm per period, 3 m/s: within the doubled limit) is still plausible then;
// without the extra cycle only the 50 mm tolerance would be left.
TEST(PosePlausibility, FullSpeedAcrossOneCycleIndex) {
  FirmwareCycle cycle(CycleConfig{});
  const std::int64_t t0 = 1'000'000'000'000;
  (void)run(cycle, 0, answer(0, 0, Pose{1.0, 2.0, 0.3}, t0 - 1'000'000, t0 - 1'000'000), t0);
  const std::int64_t now = t0 + kPeriod_ns;
  (void)run(cycle, 1, answer(1, 1, Pose{1.06, 2.0, 0.3}, now - 1'000'000, now - 21'000'000), now);
  EXPECT_EQ(cycle.counters().pose_implausible, 0U);
  EXPECT_EQ(cycle.counters().pose_pairs, 2U);
}

// The default limit comes from the paper's robot: 24 V / k_b / n * r = 2.5 m/s at most, doubled.
TEST(PosePlausibility, DefaultsFromThePaper) {
  const supervisor::SupervisorConfig c;
  const double v_wheel_max_mps = 24.0 / 0.02 / 48.0 * 0.1;  // Tables I-II
  EXPECT_DOUBLE_EQ(v_wheel_max_mps, 2.5);
  EXPECT_DOUBLE_EQ(c.max_speed_mps, 2.0 * v_wheel_max_mps);
  EXPECT_NEAR(c.max_yaw_rate_radps, 2.0 * v_wheel_max_mps / 0.3, 0.05);
  EXPECT_TRUE(supervisor::pose_move_plausible(c, 0.1, 0.0, 0.02));   // 5 m/s
  EXPECT_FALSE(supervisor::pose_move_plausible(c, 0.2, 0.0, 0.02));  // 10 m/s
  EXPECT_FALSE(supervisor::pose_move_plausible(c, NAN, 0.0, 0.02));
}

// The paper's scenarios start far from the reference (Scenario 1: ~45 m), but the robot's own pose is
// continuous: a whole lockstep run of every scenario never rejects a pose. (Scenario runs over the
// emulator node in-process.)
TEST(PosePlausibility, PaperScenariosNeverTrip) {
  for (const char* name : {"fig3", "s1", "s2"}) {
    const auto scenario = sim::find_scenario(name);
    ASSERT_TRUE(scenario.has_value());
    hal::LoopbackHub hub;
    hal::LoopbackBus fw_bus(hub);
    hal::LoopbackBus emu_bus(hub);
    constexpr std::uint64_t kSteps = 1500;  // 30 s: the large transients are early
    LockstepEmulator emu(emu_bus, *scenario, kSteps);
    CycleConfig cfg;
    ASSERT_TRUE(scenario_controller_config(name, control::ControllerKind::kSofbc, 1.0, cfg.controller));
    cfg.counters_track_k = true;
    auto cycle = std::make_unique<FirmwareCycle>(cfg);  // large: not on the stack
    auto stats = std::make_unique<LoopStats>();
    LoopOptions lo;
    lo.mode = LoopMode::kLockstep;
    lo.cycles = kSteps;
    hal::SteadyClock clock;
    EXPECT_EQ(run_loop(*cycle, fw_bus, clock, lo, *stats, nullptr, CycleObserver{}), LoopResult::kDone);
    EXPECT_EQ(emu.join(), 0);
    EXPECT_EQ(cycle->counters().pose_implausible, 0U) << name;
    EXPECT_EQ(cycle->counters().pose_stale_on_arrival, 0U) << name;
    EXPECT_EQ(cycle->counters().commands_enabled, kSteps) << name;
  }
}

// ---- the supervisor's new reasons -------------------------------------------------------------------

supervisor::SupervisorInputs healthy_inputs() {
  supervisor::SupervisorInputs in;
  in.pose_age_cycles = 0;
  in.status_age_cycles = {0, 0};
  in.heartbeat_age_cycles = {0, 0};
  in.driver_operational = {true, true};
  return in;
}

TEST(SupervisorReasons, ImplausibleRunAndPlantLost) {
  supervisor::Supervisor s;
  EXPECT_TRUE(s.update(healthy_inputs()).drive_enabled);
  supervisor::SupervisorInputs in = healthy_inputs();
  in.pose_implausible_run = 2;  // below the limit (3): still driving on the held pose
  EXPECT_TRUE(s.update(in).drive_enabled);
  in.pose_implausible_run = 3;
  supervisor::SupervisorDecision d = s.update(in);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_EQ(d.reason, FaultReason::kPoseImplausible);
  EXPECT_EQ(d.state, supervisor::SupervisorState::kFault);
  // plant_lost outranks the stale data it causes.
  in = healthy_inputs();
  in.plant_lost = true;
  in.status_age_cycles = {5, 5};
  in.pose_age_cycles = 5;
  d = s.update(in);
  EXPECT_EQ(d.reason, FaultReason::kPlantLost);
  EXPECT_NE(d.active & supervisor::reason_bit(FaultReason::kDriverStatusStale), 0U);
  EXPECT_TRUE(s.update(healthy_inputs()).drive_enabled);  // both clear when the cause is gone
  EXPECT_STREQ(supervisor::to_string(FaultReason::kPoseImplausible), "pose_implausible");
  EXPECT_STREQ(supervisor::to_string(FaultReason::kPlantLost), "plant_lost");
  EXPECT_EQ(static_cast<unsigned>(proto::FaultReasonWire::kPoseImplausible), 11U);
  EXPECT_EQ(static_cast<unsigned>(proto::FaultReasonWire::kPlantLost), 12U);
}

// ---- the plant lost -------------------------------------------------------------------------------

TEST(PlantLost, TelemetryFlagIsAFaultWithWireValue12) {
  FirmwareCycle cycle(CycleConfig{});
  for (std::uint64_t k = 0; k < 3; ++k) (void)run(cycle, k, answer(k, static_cast<std::uint8_t>(k)));
  LoopTelemetry t;
  t.plant_lost = true;
  cycle.set_loop_telemetry(t);
  const Out o = run(cycle, 3, answer(3, 3));
  EXPECT_TRUE(stopped(o));
  EXPECT_EQ(static_cast<unsigned>(o.status.reason), 12U);
  EXPECT_EQ(cycle.counters().plant_lost_cycles, 1U);
}

struct Recorder {
  std::vector<CycleRecord> records;
  static void observe(void* ctx, const CycleRecord& r, const FirmwareCycle&, const CycleTiming&) {
    static_cast<Recorder*>(ctx)->records.push_back(r);
  }
};

// Reads every frame waiting on a listener endpoint.
std::vector<CanFrame> drain(hal::LoopbackBus& bus) {
  std::vector<CanFrame> v;
  CanFrame f;
  while (bus.receive(f, 0) == hal::ReceiveResult::kOk) v.push_back(f);
  return v;
}

// The last two frames on the bus are mode-off 0 V commands to both drivers.
void expect_final_off(const std::vector<CanFrame>& frames, const LoopStats& stats) {
  ASSERT_GE(frames.size(), 2U);
  proto::MotorCommand r;
  proto::MotorCommand l;
  proto::DecodeCounters dc;
  ASSERT_EQ(proto::decode(frames[frames.size() - 2], r, dc), proto::CodecStatus::kOk);
  ASSERT_EQ(proto::decode(frames[frames.size() - 1], l, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(r.motor, proto::Motor::kRight);
  EXPECT_EQ(l.motor, proto::Motor::kLeft);
  EXPECT_EQ(r.mode, proto::MotorMode::kOff);
  EXPECT_EQ(l.mode, proto::MotorMode::kOff);
  EXPECT_EQ(r.voltage_V, 0.0);
  EXPECT_EQ(l.voltage_V, 0.0);
  EXPECT_EQ(stats.final_off_sent, 2U);
  EXPECT_EQ(stats.final_off_failed, 0U);
}

// Lockstep against an emulator that stops answering after 10 steps: the cycles that time out command
// mode off with reason plant_lost, and after max_lockstep_timeouts in a row the loop returns kPlantLost
// (instead of running on for hours) with the final mode-off pair on the bus.
TEST(PlantLost, LockstepGivesUpAfterConsecutiveTimeouts) {
  const auto scenario = sim::find_scenario("s1");
  ASSERT_TRUE(scenario.has_value());
  hal::LoopbackHub hub;
  hal::LoopbackBus fw_bus(hub);
  hal::LoopbackBus emu_bus(hub);
  hal::LoopbackBus listener(hub);
  LockstepEmulator emu(emu_bus, *scenario, 10);
  CycleConfig cfg;
  ASSERT_TRUE(scenario_controller_config("s1", control::ControllerKind::kSofbc, 1.0, cfg.controller));
  cfg.counters_track_k = true;
  static FirmwareCycle cycle(cfg);
  static LoopStats stats;
  LoopOptions lo;
  lo.mode = LoopMode::kLockstep;
  lo.cycles = 1000;
  lo.lockstep_timeout_ns = 400'000'000;  // a loaded machine must not time out a live emulator
  lo.max_lockstep_timeouts = 3;
  Recorder rec;
  hal::SteadyClock clock;
  const LoopResult r = run_loop(cycle, fw_bus, clock, lo, stats, nullptr, CycleObserver{&Recorder::observe, &rec});
  EXPECT_EQ(emu.join(), 0);
  EXPECT_EQ(r, LoopResult::kPlantLost);
  EXPECT_EQ(stats.lockstep_timeouts, 3U);
  EXPECT_EQ(stats.lockstep_timeouts_max_run, 3U);
  ASSERT_EQ(rec.records.size(), 13U);
  for (std::size_t k = 1; k < 10; ++k) EXPECT_EQ(rec.records[k].mode, proto::MotorMode::kVoltage) << k;
  for (std::size_t k = 10; k < 13; ++k) {
    EXPECT_EQ(rec.records[k].mode, proto::MotorMode::kOff) << k;
    EXPECT_EQ(rec.records[k].decision.reason, FaultReason::kPlantLost) << k;
  }
  EXPECT_EQ(stats.last_k, 13U);
  expect_final_off(drain(listener), stats);
}

// ---- the loop: final mode-off on every way out, the receive ring ---------------------------------

TEST(FinalOff, EndOfCyclesStopFlagAndStartupTimeout) {
  {
    hal::LoopbackHub hub;
    hal::LoopbackBus bus(hub);
    hal::LoopbackBus listener(hub);
    hal::ManualClock clock(0);
    static FirmwareCycle cycle(CycleConfig{});
    static LoopStats stats;
    LoopOptions lo;
    lo.cycles = 5;
    EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{}), LoopResult::kDone);
    expect_final_off(drain(listener), stats);
  }
  {
    hal::LoopbackHub hub;
    hal::LoopbackBus bus(hub);
    hal::LoopbackBus listener(hub);
    hal::ManualClock clock(0);
    static FirmwareCycle cycle(CycleConfig{});
    static LoopStats stats;
    LoopOptions lo;
    volatile std::sig_atomic_t stop = 1;
    EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, &stop, CycleObserver{}), LoopResult::kStopped);
    expect_final_off(drain(listener), stats);
  }
  {
    hal::LoopbackHub hub;
    hal::LoopbackBus bus(hub);
    hal::LoopbackBus listener(hub);
    hal::SteadyClock clock;
    static FirmwareCycle cycle(CycleConfig{});
    static LoopStats stats;
    LoopOptions lo;
    lo.mode = LoopMode::kLockstep;
    lo.startup_timeout_ns = 100'000'000;
    lo.startup_retry_ns = 50'000'000;
    EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{}), LoopResult::kStartupTimeout);
    expect_final_off(drain(listener), stats);
  }
}

// A bus that refuses every send (bus-off): the final commands are still tried, and the failure counted.
TEST(FinalOff, RefusedSendIsCounted) {
  hal::LoopbackHub hub;
  hal::LoopbackBus bus(hub);
  bus.inject_state(hal::BusState::kBusOff);
  hal::ManualClock clock(0);
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  LoopOptions lo;
  lo.cycles = 2;
  EXPECT_EQ(run_loop(cycle, bus, clock, lo, stats, nullptr, CycleObserver{}), LoopResult::kDone);
  EXPECT_EQ(stats.final_off_sent, 0U);
  EXPECT_EQ(stats.final_off_failed, 2U);
}

// Real time under a flood: 240 frames wait at the start of a cycle. The loop drains them all (nothing is
// carried over), hands the newest 128 to the cycle and counts the 112 oldest as dropped; a pose sent
// last is among the newest and judged by its receive timestamp against the rx clock.
TEST(RxRing, FloodDrainsCompletelyAndDropsOldestFirst) {
  hal::LoopbackHub hub;
  hal::LoopbackBus fw(hub);
  hal::LoopbackBus src(hub);
  hal::ManualClock clock(1'000'000'000);
  hal::ManualClock rx_clock(5'000'000'000);
  for (int i = 0; i < 234; ++i) {
    ASSERT_EQ(src.send(enc(proto::Heartbeat{proto::NodeId::kLocalisation, proto::NodeState::kOperational})),
              hal::SendResult::kOk);
  }
  for (const CanFrame& f : answer(0, 0, {}, 4'990'000'000, 4'990'000'000)) ASSERT_EQ(src.send(f), hal::SendResult::kOk);
  static FirmwareCycle cycle(CycleConfig{});
  static LoopStats stats;
  LoopOptions lo;
  lo.cycles = 1;
  lo.send_sync = false;
  lo.rx_clock = &rx_clock;
  Recorder rec;
  EXPECT_EQ(run_loop(cycle, fw, clock, lo, stats, nullptr, CycleObserver{&Recorder::observe, &rec}), LoopResult::kDone);
  EXPECT_EQ(fw.pending(), 0U);
  EXPECT_EQ(stats.rx_buffer_full, 1U);
  EXPECT_EQ(stats.rx_dropped_oldest, 240U - kRxBufferFrames);
  EXPECT_EQ(cycle.counters().frames_dropped, 240U - kRxBufferFrames);
  EXPECT_EQ(cycle.counters().frames_in, kRxBufferFrames);
  EXPECT_EQ(cycle.counters().pose_pairs, 1U);
  ASSERT_EQ(rec.records.size(), 1U);
  EXPECT_TRUE(rec.records[0].pose_fresh);
  EXPECT_EQ(rec.records[0].pose_age_cycles, 0U);  // 10 ms old
}

// ---- the CSV log ----------------------------------------------------------------------------------

std::size_t file_lines(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return 0;
  std::size_t n = 0;
  int c = 0;
  while ((c = std::fgetc(f)) != EOF) n += c == '\n' ? 1U : 0U;
  std::fclose(f);
  return n;
}

// Flushed once per second of cycle time and at every supervisor transition; the file then ends at a
// line boundary (what a SIGKILL would leave).
TEST(CycleLog, FlushedEverySecondAndAtTransitions) {
  const std::string path = ::testing::TempDir() + "fault_runtime_cycle_log.csv";
  CycleCsvLog log;
  ASSERT_TRUE(log.open(path.c_str()));
  CycleRecord r;
  r.decision.state = supervisor::SupervisorState::kRun;
  r.decision.reason = FaultReason::kNone;
  const CycleTiming t{};
  // 5 Hz, so that a second of these short lines (~80 bytes) fits the 2 KiB buffer: only the time rule flushes.
  for (std::uint64_t k = 0; k < 5; ++k) {
    r.k = k;
    r.t_s = static_cast<double>(k) * 0.2;
    log.write(r, t);
  }
  EXPECT_EQ(file_lines(path), 0U);  // 0.8 s: still buffered
  r.k = 5;
  r.t_s = 1.0;
  log.write(r, t);
  EXPECT_EQ(file_lines(path), 7U);  // header + 6 lines
  r.k = 6;
  r.t_s = 1.2;
  r.decision.state = supervisor::SupervisorState::kFault;
  r.decision.reason = FaultReason::kPlantLost;
  log.write(r, t);
  EXPECT_EQ(file_lines(path), 8U);  // the transition is on disk at once
  EXPECT_EQ(log.flushes(), 2U);
  EXPECT_TRUE(log.close());
  EXPECT_EQ(log.write_errors(), 0U);
  std::remove(path.c_str());
}

// Long lines (every double 24 characters) at a fast rate: the buffer (2 KiB) is flushed before it could
// fill in the middle of a line, so the file ends at a line boundary after every write, well within 1 s.
TEST(CycleLog, NeverCutsALineWhenTheBufferFills) {
  const std::string path = ::testing::TempDir() + "fault_runtime_cycle_log_long.csv";
  CycleCsvLog log;
  ASSERT_TRUE(log.open(path.c_str()));
  CycleRecord r;
  r.decision.state = supervisor::SupervisorState::kRun;
  r.decision.reason = FaultReason::kNone;
  const double v = -1.2345678901234567e-300;
  r.meas.y_m = control::Vec2::Constant(v);
  r.meas.phi_rad = v;
  r.ctrl.yd_m = control::Vec2::Constant(v);
  r.ctrl.e_m = control::Vec2::Constant(v);
  r.ctrl.u_V = control::Vec2::Constant(v);
  r.u_cmd_V = control::Vec2::Constant(v);
  r.ctrl.theta_hat = control::Vec4::Constant(v);
  r.ctrl.rho_hat = v;
  r.ctrl.yhat_m = control::Vec2::Constant(v);
  r.ctrl.yhat_dot_mps = control::Vec2::Constant(v);
  const CycleTiming t{};
  std::uint64_t last_size = 0;
  for (std::uint64_t k = 0; k < 200; ++k) {  // 0.2 s of cycle time at 1 kHz: no time-based flush
    r.k = k;
    r.t_s = static_cast<double>(k) * 1e-3;
    log.write(r, t);
    std::FILE* f = std::fopen(path.c_str(), "rb");
    ASSERT_NE(f, nullptr);
    std::string text;
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    std::fclose(f);
    ASSERT_TRUE(text.empty() || text.back() == '\n') << "cut line after k " << k;
    last_size = text.size();
  }
  EXPECT_GT(log.flushes(), 50U);   // 200 lines of ~850 bytes through a 2 KiB buffer
  EXPECT_GT(last_size, 100'000U);  // and they reached the file
  EXPECT_TRUE(log.close());
  std::remove(path.c_str());
}

// A write that fails is reported by close(), never "ok".
TEST(CycleLog, FailedWriteReported) {
  CycleCsvLog log;
  if (!log.open("/dev/full")) GTEST_SKIP() << "no /dev/full";
  CycleRecord r;
  for (std::uint64_t k = 0; k < 60; ++k) {
    r.k = k;
    r.t_s = static_cast<double>(k) * 0.02;
    log.write(r, CycleTiming{});
  }
  EXPECT_FALSE(log.close());
  EXPECT_GT(log.write_errors(), 0U);
}

}  // namespace
}  // namespace wmr::runtime
