// Unit tests of the clock-free firmware cycle (firmware/runtime/firmware_cycle): decoding, freshness,
// the supervisor's decisions on the outgoing commands, and determinism.
#include "firmware/runtime/firmware_cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "firmware/runtime/pose_wire.hpp"

#include "tests/runtime/firmware_cycle_test_support.hpp"

namespace wmr::runtime {
namespace {

// With healthy inputs the commands are the controller's, saturated and rounded as the wire does.
TEST(FirmwareCycle, HealthyCycleSendsControllerCommand) {
  CycleConfig cfg;
  FirmwareCycle cycle(cfg);
  control::TrackingController ref(cfg.controller);
  for (std::uint64_t k = 0; k < 20; ++k) {
    const Inputs in{};
    const Out o = run(cycle, k, frames_for(k, in));
    ASSERT_EQ(o.n, 4U);
    ASSERT_TRUE(driving(o)) << "k " << k;
    const control::Measurement m = measurement_from_pose(cfg.controller.geometry, quantize_pose({1.0, 2.0, 0.3}));
    control::ControlOutput co;
    ASSERT_EQ(ref.step(static_cast<double>(k) * 0.02, 0.02, m, co), control::StepStatus::kOk);
    EXPECT_EQ(o.right.voltage_V, wire_voltage_V(co.u_V(0)));
    EXPECT_EQ(o.left.voltage_V, wire_voltage_V(co.u_V(1)));
    EXPECT_EQ(o.right.counter, static_cast<std::uint8_t>(k));
    EXPECT_LE(std::fabs(o.right.voltage_V), 24.0);
  }
  EXPECT_EQ(cycle.counters().pose_pairs, 20U);
  EXPECT_EQ(cycle.counters().decode.rejected(), 0U);
}

// Telemetry carries the supervisor state and reason with the DBC's values.
TEST(FirmwareCycle, TelemetryCarriesSupervisorState) {
  FirmwareCycle cycle(CycleConfig{});
  Out o = run(cycle, 0, {});
  ASSERT_EQ(o.n, 4U);
  proto::ControllerStatus st;
  proto::DecodeCounters dc;
  ASSERT_EQ(proto::decode(o.frames[2], st, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(st.state, proto::SupervisorStateWire::kInit);
  EXPECT_EQ(st.reason, proto::FaultReasonWire::kEStop == st.reason ? proto::FaultReasonWire::kNone : st.reason);
  o = run(cycle, 1, frames_for(1, Inputs{}));
  ASSERT_EQ(proto::decode(o.frames[2], st, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(st.state, proto::SupervisorStateWire::kRun);
  EXPECT_EQ(st.reason, proto::FaultReasonWire::kNone);
}

// Without any input nothing is driven.
TEST(FirmwareCycle, NoInputNoDrive) {
  FirmwareCycle cycle(CycleConfig{});
  for (std::uint64_t k = 0; k < 5; ++k) EXPECT_TRUE(stopped(run(cycle, k, {})));
  EXPECT_EQ(cycle.last().decision.state, supervisor::SupervisorState::kInit);
}

// Pose frames stop: both commands are 0 V within 3 cycles; resume: driving again at once.
TEST(FirmwareCycle, PoseLossStopsWithinThreeCyclesAndResumes) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 50; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  Inputs no_pose;
  no_pose.pose = false;
  const std::uint64_t first_missing = k;
  const std::uint64_t resets_before = cycle.counters().controller_resets;
  std::uint64_t first_stop = 0;
  for (; k < first_missing + 10; ++k) {
    const Out o = run(cycle, k, frames_for(k, no_pose));
    if (stopped(o) && first_stop == 0) first_stop = k;
  }
  ASSERT_NE(first_stop, 0U);
  EXPECT_LT(first_stop - first_missing, 3U);
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kPoseStale);
  EXPECT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  EXPECT_EQ(cycle.counters().controller_resets, resets_before + 1U);  // the observer restarted once
  EXPECT_EQ(cycle.counters().pose_counter_gaps, 1U);
}

// EStop: stopped until an EStopReset with the right key and the nonce of the firmware's challenge; a wrong
// key or nonce is rejected and counted.
TEST(FirmwareCycle, EStopLatchesUntilReset) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 5; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  auto f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStop{proto::EStopReason::kTest}));
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  for (; k < 30; ++k) ASSERT_TRUE(stopped(run(cycle, k, frames_for(k, Inputs{}))));
  EXPECT_EQ(cycle.last().decision.state, supervisor::SupervisorState::kEStop);
  // A reset frame with a wrong key.
  f = frames_for(k, Inputs{});
  CanFrame bad = enc(proto::EStopReset{});
  bad.data[0] = 0x00;
  reseal(bad);
  f.push_back(bad);
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  EXPECT_EQ(cycle.counters().decode.out_of_range, 1U);
  // The right key with a corrupted CRC (E2E): rejected and counted, no reset.
  f = frames_for(k, Inputs{});
  CanFrame corrupt = enc(proto::EStopReset{});
  corrupt.data[1] ^= 0x10U;
  f.push_back(corrupt);
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  EXPECT_EQ(cycle.counters().decode.bad_crc, 1U);
  // The right key without the nonce of the firmware's challenge: rejected and counted, no reset.
  proto::ResetChallenge rc;
  ASSERT_TRUE(cycle.reset_challenge(rc));
  f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStopReset{0, rc.nonce ^ 1U}));
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  EXPECT_EQ(cycle.counters().resets_wrong_nonce, 1U);
  f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStopReset{0, rc.nonce}));
  EXPECT_TRUE(driving(run(cycle, k++, f)));
  EXPECT_FALSE(cycle.reset_challenge(rc));  // nothing latched: no challenge published
}

// A driver fault bit stops both motors; clearing it resumes.
TEST(FirmwareCycle, DriverFaultStops) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 5; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  Inputs faulty;
  faulty.fault_l = proto::kFaultOvercurrent;
  EXPECT_TRUE(stopped(run(cycle, k, frames_for(k, faulty))));
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kDriverFault);
  ++k;
  EXPECT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
}

// Missing driver status or heartbeats stop the motors.
TEST(FirmwareCycle, MissingStatusOrHeartbeatStops) {
  FirmwareCycle cycle(CycleConfig{});
  Inputs no_status;
  no_status.status = false;
  std::uint64_t k = 0;
  for (; k < 5; ++k) EXPECT_TRUE(stopped(run(cycle, k, frames_for(k, no_status))));
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kDriverStatusStale);
  Inputs no_hb;
  no_hb.heartbeat = false;
  // Heartbeats come every 5th cycle in practice: first one, then none for 15 cycles.
  ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  ++k;
  std::uint64_t stopped_at = 0;
  for (std::uint64_t i = 0; i < 20; ++i, ++k) {
    if (stopped(run(cycle, k, frames_for(k, no_hb))) && stopped_at == 0) stopped_at = i + 1;
  }
  EXPECT_EQ(stopped_at, 15U);
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kDriverHeartbeatStale);
}

// A bus-off bus (reported by the loop) stops the motors; driving resumes when the bus recovers.
TEST(FirmwareCycle, BusOffStops) {
  FirmwareCycle cycle(CycleConfig{});
  ASSERT_TRUE(driving(run(cycle, 0, frames_for(0, Inputs{}))));
  LoopTelemetry tel;
  tel.bus_off = true;
  cycle.set_loop_telemetry(tel);
  EXPECT_TRUE(stopped(run(cycle, 1, frames_for(1, Inputs{}))));
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kBusOff);
  cycle.set_loop_telemetry(LoopTelemetry{});
  EXPECT_TRUE(driving(run(cycle, 2, frames_for(2, Inputs{}))));
}

// Malformed frames are rejected and counted, never fatal; the good frames of the cycle still count.
TEST(FirmwareCycle, MalformedFramesCounted) {
  FirmwareCycle cycle(CycleConfig{});
  auto f = frames_for(0, Inputs{});
  CanFrame short_pose = enc(proto::PoseXY{1.0, 2.0, 0});
  short_pose.dlc = 5;
  CanFrame rtr = enc(proto::MotorStatus{proto::Motor::kRight, 0, 0.0, 0, 0});
  rtr.rtr = true;
  CanFrame foreign;
  foreign.id = 0x555;
  foreign.dlc = 2;
  f.insert(f.begin(), {short_pose, rtr, foreign});
  const Out o = run(cycle, 0, f);
  EXPECT_TRUE(driving(o));
  EXPECT_EQ(cycle.counters().decode.wrong_dlc, 1U);
  EXPECT_EQ(cycle.counters().decode.wrong_format, 1U);
  EXPECT_EQ(cycle.counters().frames_unknown, 1U);
}

// PoseXY and PoseHeading pair only by equal counters.
TEST(FirmwareCycle, PosePairsByCounter) {
  FirmwareCycle cycle(CycleConfig{});
  auto f = frames_for(0, Inputs{});
  for (auto& fr : f) {
    if (fr.id == proto::kIdPoseHeading) fr.data[4] = 7;  // heading counter 7, XY counter 0
  }
  EXPECT_TRUE(stopped(run(cycle, 0, f)));
  EXPECT_EQ(cycle.counters().pose_pairs, 0U);
}

// A pose without a fix (quality 0) is not used.
TEST(FirmwareCycle, NoFixNotUsed) {
  FirmwareCycle cycle(CycleConfig{});
  auto f = frames_for(0, Inputs{});
  for (auto& fr : f) {
    if (fr.id == proto::kIdPoseHeading) {
      fr.data[5] = 0;
      reseal(fr);
    }
  }
  EXPECT_TRUE(stopped(run(cycle, 0, f)));
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kPoseQuality);
  EXPECT_FALSE(cycle.last().stepped);
}

// Same inputs, same outputs: two cycles fed identically produce identical frames.
TEST(FirmwareCycle, Deterministic) {
  FirmwareCycle a(CycleConfig{});
  FirmwareCycle b(CycleConfig{});
  for (std::uint64_t k = 0; k < 200; ++k) {
    Inputs in;
    in.x0_m = 1.0 + 0.01 * static_cast<double>(k);
    in.pose = (k % 37) != 5;
    const auto f = frames_for(k, in);
    const Out oa = run(a, k, f);
    const Out ob = run(b, k, f);
    ASSERT_EQ(oa.n, ob.n);
    for (std::size_t i = 0; i < oa.n; ++i) ASSERT_TRUE(same_content(oa.frames[i], ob.frames[i])) << k << " " << i;
  }
}

// Commands beyond the driver range are saturated to +-24 V before encoding.
TEST(FirmwareCycle, CommandSaturatedTo24V) {
  CycleConfig cfg;
  FirmwareCycle cycle(cfg);
  // Far from the reference: the first commands are large.
  Inputs in;
  in.x0_m = 500.0;
  in.y0_m = 100.0;
  in.phi_rad = -3.14159;
  double peak = 0.0;
  for (std::uint64_t k = 0; k < 100; ++k) {
    const Out o = run(cycle, k, frames_for(k, in));
    peak = std::fmax(peak, std::fmax(std::fabs(o.right.voltage_V), std::fabs(o.left.voltage_V)));
    EXPECT_LE(std::fabs(o.right.voltage_V), 24.0);
  }
  EXPECT_GT(peak, 1.0);
}

}  // namespace
}  // namespace wmr::runtime
