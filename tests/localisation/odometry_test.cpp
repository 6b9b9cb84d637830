// Wheel odometry (firmware/localisation/wheel_odometry.hpp) and the firmware cycle on it: counter wrap and
// quantisation per profile, a wheel standing still, reversing, a lost feedback frame, wrong polarity, the
// pose's age = the wheel data's age.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include "firmware/drivers/vesc_profile.hpp"
#include "firmware/localisation/wheel_odometry.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "hal/protocol/canopen.hpp"
#include "sim/wheel_encoders.hpp"

namespace wmr::localisation {
namespace {

namespace proto = hal::protocol;
using drivers::ProfileKind;
using hal::CanFrame;

constexpr double kPi = std::numbers::pi;
constexpr double kCountsPerRev = 4096.0 * 48.0;

OdometryParams params(double cpr = kCountsPerRev) {
  OdometryParams p;
  p.wheel_radius_m = 0.1;
  p.half_track_m = 0.3;
  p.counts_per_wheel_rev = cpr;
  return p;
}

// Counts of a wheel angle at the emulator's resolution (rounded and wrapped as an emulated driver's).
std::int32_t counts(double wheel_rad, double cpr = kCountsPerRev) { return sim::encoder_counts(wheel_rad, cpr); }

// The profiles' counters per wheel revolution follow their documented encodings.
TEST(WheelOdometry, CountsPerWheelRevolutionPerProfile) {
  CounterScaling s;
  s.encoder_counts_per_rev = 1000.0;
  s.gear_ratio = 20.0;
  s.vesc_pole_pairs = 7.0;
  s.cia402_increments_per_rev = 4096.0;
  s.cia402_gear_ratio = 48.0;
  EXPECT_EQ(counts_per_wheel_rev(ProfileKind::kNative, s), 20000.0);
  EXPECT_EQ(counts_per_wheel_rev(ProfileKind::kVesc, s), 6.0 * 7.0 * 20.0);  // 6 steps per electrical revolution
  EXPECT_EQ(counts_per_wheel_rev(ProfileKind::kCia402, s), 4096.0 * 48.0);
}

// A 32-bit counter wrapping between two samples costs nothing: the increment is taken modulo 2^32.
TEST(WheelOdometry, CounterWrapIsAnIncrement) {
  EXPECT_EQ(counter_delta(std::numeric_limits<std::int32_t>::min() + 5, std::numeric_limits<std::int32_t>::max() - 4),
            10);
  EXPECT_EQ(counter_delta(std::numeric_limits<std::int32_t>::max() - 4, std::numeric_limits<std::int32_t>::min() + 5),
            -10);
  // Straight ahead across the wrap: the same pose as the same motion starting from 0.
  for (const double cpr : {4096.0 * 48.0, 6.0 * 7.0 * 48.0, 4096.0 * 48.0 * 10.0}) {
    WheelOdometry wrapped(params(cpr)), plain(params(cpr));
    const std::int64_t start = std::numeric_limits<std::int32_t>::max() - static_cast<std::int64_t>(cpr) / 4;
    for (int k = 0; k <= 100; ++k) {
      const auto inc = static_cast<std::int64_t>(std::llround(k * cpr / 200.0));  // half a revolution in 100 samples
      const std::int32_t c = sim::wrap_counter32(start + inc);
      wrapped.update(c, c);
      plain.update(static_cast<std::int32_t>(inc), static_cast<std::int32_t>(inc));
    }
    EXPECT_EQ(wrapped.pose().x0_m, plain.pose().x0_m) << cpr;
    EXPECT_NEAR(wrapped.pose().x0_m, kPi * 0.1, 1e-12) << cpr;  // half a wheel revolution of r = 0.1 m
    EXPECT_EQ(wrapped.pose().phi_rad, 0.0);
  }
}

// Quantisation: the pose error of a drive along a circle stays within the bound the resolution gives
// (a count is 2 pi r / cpr of travel per wheel; heading error <= r 2 pi / cpr / b per sample, not accumulating
// since counts are absolute).
TEST(WheelOdometry, QuantisationErrorIsBounded) {
  for (const double cpr : {kCountsPerRev, 6.0 * 7.0 * 48.0, 1024.0}) {
    WheelOdometry odo(params(cpr));
    const double r = 0.1, b = 0.3;
    const double w_r = 2.0, w_l = 1.0;  // wheel rates (rad/s): a circle
    const double dt = 0.02;
    double x = 0.0, y = 0.0, phi = 0.0;
    double worst_phi = 0.0, worst_xy = 0.0;
    for (int k = 0; k <= 2000; ++k) {
      const double t = k * dt;
      odo.update(counts(w_r * t, cpr), counts(w_l * t, cpr));
      const double v = r * (w_r + w_l) / 2.0, om = r * (w_r - w_l) / (2.0 * b);
      phi = om * t;
      x = v / om * std::sin(phi);
      y = v / om * (1.0 - std::cos(phi));
      worst_phi = std::max(worst_phi, std::fabs(odo.pose().phi_rad - phi));
      worst_xy = std::max(worst_xy, std::hypot(odo.pose().x0_m - x, odo.pose().y0_m - y));
    }
    const double count_m = 2.0 * kPi * r / cpr;  // travel of one count
    EXPECT_LE(worst_phi, count_m / b) << cpr;    // both wheels off by half a count, opposite: 2 * 0.5 count / (2 b)
    EXPECT_LE(worst_xy, 40.0 * 2.0 * count_m) << cpr;  // heading quantisation integrated over the 4 m arc
    EXPECT_GT(worst_phi, 0.0) << cpr;                  // the counts really are quantised
  }
}

// Exact integration (Eq. 1): constant wheel rates drive a circle; one sample or many over the same
// constant-rate motion give the same pose, and a whole turn comes back to the start.
TEST(WheelOdometry, ExactArcForAnyInterval) {
  const double r = 0.1, b = 0.3;
  const double cpr = 2.0 * kPi * 1000.0;  // 1000 counts per rad of wheel
  // A full turn: r (th_R - th_L) / (2 b) = 2 pi with th_L = 10 rad, th_R = th_L + 4 pi b / r.
  const double th_l = 10.0, th_r = th_l + 4.0 * kPi * b / r;
  for (const int samples : {4, 40, 400}) {
    WheelOdometry odo(params(cpr));
    for (int k = 0; k <= samples; ++k) {
      odo.update(static_cast<std::int32_t>(std::llround(th_r * 1000.0 * k / samples)),
                 static_cast<std::int32_t>(std::llround(th_l * 1000.0 * k / samples)));
    }
    EXPECT_NEAR(odo.pose().phi_rad, 2.0 * kPi, 1e-3 * r / b) << samples;  // within a count
    EXPECT_NEAR(odo.pose().x0_m, 0.0, 1e-3) << samples;
    EXPECT_NEAR(odo.pose().y0_m, 0.0, 1e-3) << samples;
  }
  // Half a turn in 1 sample and in 50: the same point (chord of the exact arc, not a straight-line guess).
  WheelOdometry one(params(cpr)), many(params(cpr));
  one.update(0, 0);
  one.update(static_cast<std::int32_t>(std::llround(th_r * 500.0)),
             static_cast<std::int32_t>(std::llround(th_l * 500.0)));
  for (int k = 0; k <= 50; ++k) {
    many.update(static_cast<std::int32_t>(std::llround(th_r * 500.0 * k / 50)),
                static_cast<std::int32_t>(std::llround(th_l * 500.0 * k / 50)));
  }
  EXPECT_NEAR(one.pose().x0_m, many.pose().x0_m, 2e-4);
  EXPECT_NEAR(one.pose().y0_m, many.pose().y0_m, 2e-4);
  const double radius = (r * (th_r + th_l) / 2.0) / (2.0 * kPi);  // arc length of a full turn / 2 pi
  EXPECT_NEAR(one.pose().y0_m, 2.0 * radius, 1e-3);               // half a circle: across the diameter
}

// A wheel standing still: the robot turns about it (phi changes, P_0 moves on a circle of radius b).
TEST(WheelOdometry, OneWheelStandingStill) {
  WheelOdometry odo(params());
  odo.update(0, 12345);
  EXPECT_EQ(odo.pose().x0_m, 0.0);
  for (int k = 1; k <= 100; ++k) odo.update(counts(0.0), 12345);  // both still: no motion at all
  EXPECT_EQ(odo.pose().x0_m, 0.0);
  EXPECT_EQ(odo.pose().y0_m, 0.0);
  EXPECT_EQ(odo.pose().phi_rad, 0.0);
  // Right wheel turns, left stands: phi = r th_R / (2 b), P_0 on the circle of radius b about the left wheel.
  const double th = 3.0;
  odo.update(counts(th), 12345);
  const double phi = 0.1 * th / 0.6;
  EXPECT_NEAR(odo.pose().phi_rad, phi, 1e-5);
  EXPECT_NEAR(odo.pose().x0_m, 0.3 * std::sin(phi), 1e-5);
  EXPECT_NEAR(odo.pose().y0_m, 0.3 * (1.0 - std::cos(phi)), 1e-5);
}

// Reversing: driving forwards then backwards along the same wheel counts returns to the start exactly.
TEST(WheelOdometry, ReversingReturnsToTheStart) {
  OdometryParams p = params();
  p.initial_x0_m = 1.5;
  p.initial_y0_m = -2.0;
  p.initial_phi_rad = 0.7;
  WheelOdometry odo(p);
  std::vector<std::array<std::int32_t, 2>> path;
  for (int k = 0; k <= 200; ++k) path.push_back({counts(0.05 * k), counts(0.03 * k)});
  for (const auto& c : path) odo.update(c[0], c[1]);
  EXPECT_GT(std::hypot(odo.pose().x0_m - 1.5, odo.pose().y0_m + 2.0), 0.5);
  // Backwards along the same counters, one sample at a time: the same arcs with the sign reversed.
  for (auto it = path.rbegin(); it != path.rend(); ++it) odo.update((*it)[0], (*it)[1]);
  EXPECT_NEAR(odo.pose().x0_m, 1.5, 1e-12);
  EXPECT_NEAR(odo.pose().y0_m, -2.0, 1e-12);
  EXPECT_NEAR(odo.pose().phi_rad, 0.7, 1e-12);
}

// Wrong polarity: a left counter that counts down going forwards, configured as inverted, gives the same
// pose as a normal one; left at normal it reads a spin on the spot instead of a straight run (documented in
// docs/localisation.md: the start-up check is a straight run).
TEST(WheelOdometry, PolarityInvertedCounterMatchesNormal) {
  OdometryParams inv = params();
  inv.polarity = {WheelPolarity::kNormal, WheelPolarity::kInverted};
  WheelOdometry a(params()), b(inv), wrong(params());
  for (int k = 0; k <= 100; ++k) {
    const std::int32_t c = counts(0.1 * k);
    a.update(c, c);
    b.update(c, static_cast<std::int32_t>(-static_cast<std::int64_t>(c)));
    wrong.update(c, static_cast<std::int32_t>(-static_cast<std::int64_t>(c)));
  }
  EXPECT_EQ(a.pose().x0_m, b.pose().x0_m);
  EXPECT_EQ(a.pose().phi_rad, b.pose().phi_rad);
  EXPECT_NEAR(a.pose().x0_m, 10.0 * 0.1, 1e-5);  // 10 rad of wheel, r = 0.1 m
  EXPECT_NEAR(wrong.pose().x0_m, 0.0, 1e-5);     // spinning in place
  EXPECT_NEAR(wrong.pose().phi_rad, 0.1 * 20.0 / 0.6, 1e-4);
}

// The polarity check: a counter moving against the commanded voltage most of the time is suspected; braking
// transients (a minority of intervals against the command) are not; small commands are not judged.
TEST(WheelOdometry, PolarityCheckFlagsACounterAgainstItsCommand) {
  PolarityCheck pc;
  for (int k = 0; k < 30; ++k) pc.add({6.0, 6.0}, {0.01, -0.01});  // left moves against +6 V every time
  EXPECT_FALSE(pc.suspect(0));
  EXPECT_TRUE(pc.suspect(1));
  PolarityCheck braking;
  for (int k = 0; k < 100; ++k) braking.add({6.0, 6.0}, {0.01, k % 5 == 0 ? -0.01 : 0.01});  // 20 % against
  EXPECT_FALSE(braking.suspect(0));
  EXPECT_FALSE(braking.suspect(1));
  PolarityCheck small;
  for (int k = 0; k < 100; ++k) small.add({1.0, -1.0}, {-0.01, 0.01});  // below kPolarityCheckMin_V: not judged
  EXPECT_EQ(small.against_command[0] + small.against_command[1], 0U);
  PolarityCheck still;
  for (int k = 0; k < 100; ++k) still.add({12.0, 12.0}, {0.0, 0.0});  // a wheel that does not move: no verdict
  EXPECT_FALSE(still.suspect(0));
}

// The check is a start-up check: a wheel that passed its first kPolarityCheckWindowSamples informative
// intervals is never suspected later (an obstacle holding it back mid-run is no polarity error).
TEST(WheelOdometry, PolarityCheckDecidesWithinItsWindow) {
  PolarityCheck pc;
  for (std::uint32_t k = 0; k < kPolarityCheckWindowSamples; ++k) pc.add({6.0, 6.0}, {0.01, 0.01});
  EXPECT_TRUE(pc.passed[0] && pc.passed[1]);
  for (int k = 0; k < 5000; ++k) pc.add({6.0, 6.0}, {-0.01, -0.01});  // later: always against, not judged
  EXPECT_FALSE(pc.suspect(0));
  EXPECT_FALSE(pc.suspect(1));
  EXPECT_EQ(pc.against_command[0], 0U);
}

// The thresholds are times: 0.5 s against the command within 5 s at every rate, never fewer samples than at
// 50 Hz; a command limit below 2 V lowers the voltage threshold to half of it.
TEST(WheelOdometry, PolarityCheckThresholdsAreTimesAtEveryRate) {
  const PolarityCheckParams p50 = polarity_check_params(0.02, 0.0);
  EXPECT_EQ(p50.suspect_samples, kPolaritySuspectSamples);
  EXPECT_EQ(p50.window_samples, kPolarityCheckWindowSamples);
  EXPECT_EQ(p50.min_V, kPolarityCheckMin_V);
  const PolarityCheckParams p500 = polarity_check_params(0.002, 24.0);
  EXPECT_EQ(p500.suspect_samples, 250U);
  EXPECT_EQ(p500.window_samples, 2500U);
  EXPECT_EQ(p500.min_V, kPolarityCheckMin_V);
  const PolarityCheckParams p20 = polarity_check_params(0.05, 0.0);
  EXPECT_EQ(p20.suspect_samples, kPolaritySuspectSamples);
  EXPECT_EQ(p20.window_samples, kPolarityCheckWindowSamples);
  EXPECT_DOUBLE_EQ(polarity_check_params(0.02, 1.9).min_V, 0.95);
  // At 500 Hz, 50 ms against the command (a start-up transient) is no suspicion; 0.5 s is.
  PolarityCheck pc;
  pc.params = p500;
  for (int k = 0; k < 25; ++k) pc.add({6.0, 6.0}, {-0.01, 0.01});
  EXPECT_FALSE(pc.suspect(0));
  for (int k = 25; k < 250; ++k) pc.add({6.0, 6.0}, {-0.01, 0.01});
  EXPECT_TRUE(pc.suspect(0));
  EXPECT_FALSE(pc.suspect(1));
  // A command of 1 V counts under a 1.9 V limit (threshold 0.95 V), not under the default 2 V.
  PolarityCheck low;
  low.params = polarity_check_params(0.02, 1.9);
  PolarityCheck dflt;
  for (int k = 0; k < 30; ++k) {
    low.add({1.0, 1.0}, {-0.01, -0.01});
    dflt.add({1.0, 1.0}, {-0.01, -0.01});
  }
  EXPECT_TRUE(low.suspect(0));
  EXPECT_FALSE(dflt.suspect(0));
}

// ---- The firmware cycle on odometry --------------------------------------------------------------------

CanFrame enc(const auto& msg) {
  CanFrame f;
  EXPECT_EQ(proto::encode(msg, f), proto::CodecStatus::kOk);
  return f;
}

runtime::CycleConfig odometry_cycle(ProfileKind kind) {
  runtime::CycleConfig cc;
  cc.counters_track_k = true;
  cc.pose_source = PoseSource::kOdometry;
  cc.drivers.kind = kind;
  cc.odometry = params();
  cc.odometry.wheel_radius_m = cc.controller.geometry.wheel_radius_m;
  cc.odometry.half_track_m = cc.controller.geometry.half_track_m;
  return cc;
}

// Native: the frames of one cycle with the given encoder ticks (and, optionally, an external pose that
// must be ignored).
std::vector<CanFrame> native_frames(std::uint64_t k, std::int32_t right, std::int32_t left, bool with_right = true,
                                    bool with_pose = false) {
  const auto c = static_cast<std::uint8_t>(k & 0xFFU);
  std::vector<CanFrame> v;
  v.push_back(enc(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}));
  v.push_back(enc(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}));
  if (with_pose) {
    v.push_back(enc(proto::PoseXY{100.0, 100.0, c}));
    v.push_back(enc(proto::PoseHeading{1.0, c, 100}));
  }
  if (with_right) v.push_back(enc(proto::MotorStatus{proto::Motor::kRight, right, 0.0, 0, c}));
  v.push_back(enc(proto::MotorStatus{proto::Motor::kLeft, left, 0.0, 0, c}));
  return v;
}

// Native on odometry: the pose is y = h(q) (Eq. 49) of the odometry; external pose frames are ignored;
// the counters wrap; a lost right MotorStatus holds the pose (age 1), the next one catches up exactly.
TEST(OdometryCycle, NativeWrapLostFrameAndStale) {
  const runtime::CycleConfig cc = odometry_cycle(ProfileKind::kNative);
  runtime::FirmwareCycle cycle(cc);
  std::array<CanFrame, runtime::kMaxFramesOut> out{};
  const double cpr = cc.odometry.counts_per_wheel_rev;
  const std::int64_t start = std::numeric_limits<std::int32_t>::max() - 1000;  // wraps within the first cycles
  auto c_at = [&](std::uint64_t k) { return sim::wrap_counter32(start + static_cast<std::int64_t>(k) * 500); };
  WheelOdometry reference(cc.odometry);
  for (std::uint64_t k = 0; k < 20; ++k) {
    const bool lose_right = k == 10;
    const auto frames = native_frames(k, c_at(k), c_at(k), !lose_right, true);
    (void)cycle.process(k, frames, out);
    if (!lose_right) reference.update(c_at(k), c_at(k));
    const runtime::CycleRecord& r = cycle.last();
    EXPECT_EQ(r.pose_age_cycles, lose_right ? 1U : 0U) << k;
    EXPECT_EQ(r.pose_fresh, !lose_right) << k;
    const control::Vec2 y = control::lookahead_point(cc.controller.geometry, reference.pose().x0_m,
                                                     reference.pose().y0_m, reference.pose().phi_rad);
    EXPECT_EQ(r.meas.y_m(0), y(0)) << k;
    EXPECT_EQ(r.meas.y_m(1), y(1)) << k;
    EXPECT_TRUE(r.stepped) << k;
  }
  // 19 increments of 500 counts, straight ahead (the lost frame's increment is in the next one).
  EXPECT_NEAR(reference.pose().x0_m, 19.0 * 500.0 / cpr * 2.0 * kPi * cc.odometry.wheel_radius_m, 1e-12);
  EXPECT_EQ(cycle.counters().pose_frames_ignored, 40U);
  EXPECT_EQ(cycle.counters().pose_pairs, 0U);
  EXPECT_EQ(cycle.counters().odometry_samples, 19U);
  // The right driver falls silent: the pose goes stale by the supervisor's rule, the motors go off.
  for (std::uint64_t k = 20; k < 20 + cc.supervisor.pose_stale_cycles + 1; ++k) {
    (void)cycle.process(k, native_frames(k, 0, c_at(k), false), out);
  }
  EXPECT_GE(cycle.last().pose_age_cycles, cc.supervisor.pose_stale_cycles);
  EXPECT_FALSE(cycle.last().decision.drive_enabled);
  EXPECT_EQ(cycle.last().mode, proto::MotorMode::kOff);
}

// The start-up polarity check in the cycle: a left counter that moves against every command (an inverted
// counter with left_polarity = normal) latches the fault odometry_polarity: the motors go off and stay off
// when the counters agree again (until restart). The same run with both counters following their commands
// never latches it.
TEST(OdometryCycle, WrongPolarityLatchesAFaultWithinTheFirstSecond) {
  for (const bool inverted_left : {true, false}) {
    const runtime::CycleConfig cc = odometry_cycle(ProfileKind::kNative);
    runtime::FirmwareCycle cycle(cc);
    std::array<CanFrame, runtime::kMaxFramesOut> out{};
    std::int64_t right = 0;
    std::int64_t left = 0;
    std::uint64_t latched_at = 0;
    constexpr std::uint64_t kCycles = 400;
    control::Vec2 applied = control::Vec2::Zero();  // the drivers apply the previous cycle's command
    for (std::uint64_t k = 0; k < kCycles; ++k) {
      const auto c = static_cast<std::uint8_t>(k & 0xFFU);
      const std::vector<CanFrame> frames{
          enc(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}),
          enc(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}),
          enc(proto::MotorStatus{proto::Motor::kRight, sim::wrap_counter32(right), applied(0), 0, c}),
          enc(proto::MotorStatus{proto::Motor::kLeft, sim::wrap_counter32(left), applied(1), 0, c})};
      (void)cycle.process(k, frames, out);
      // The wheels turn the way they are pushed; the left counter reports it mirrored when inverted (only
      // for the first 100 cycles: then it agrees again, and the fault must stay).
      const control::Vec2 u = cycle.last().u_cmd_V;
      applied = u;
      const auto step = [](double u_V) { return u_V > 0.0 ? 200 : (u_V < 0.0 ? -200 : 0); };
      right += step(u(0));
      left += (inverted_left && k < 100 ? -1 : 1) * step(u(1));
      if (latched_at == 0 && cycle.counters().odometry_polarity_fault[1]) latched_at = k;
    }
    const runtime::CycleRecord& r = cycle.last();
    if (inverted_left) {
      EXPECT_GT(latched_at, 0U);
      EXPECT_LT(latched_at, 100U) << "the check decides within the first 2 s at 50 Hz";
      EXPECT_EQ(cycle.counters().odometry_polarity_fault_k, latched_at);
      EXPECT_FALSE(cycle.counters().odometry_polarity_fault[0]);
      EXPECT_EQ(r.decision.reason, supervisor::FaultReason::kOdometryPolarity);
      EXPECT_FALSE(r.decision.drive_enabled);
      EXPECT_EQ(r.mode, proto::MotorMode::kOff);
      EXPECT_LT(cycle.counters().commands_enabled, latched_at + 1);
    } else {
      EXPECT_EQ(latched_at, 0U);
      EXPECT_FALSE(cycle.counters().odometry_polarity_fault[0] || cycle.counters().odometry_polarity_fault[1]);
      EXPECT_TRUE(r.decision.drive_enabled);
      EXPECT_EQ(cycle.counters().commands_enabled, kCycles);
    }
  }
}

// VESC on odometry: the STATUS_5 tachometer (6 steps per electrical revolution) across the 32-bit wrap.
TEST(OdometryCycle, VescTachometerWrap) {
  runtime::CycleConfig cc = odometry_cycle(ProfileKind::kVesc);
  cc.odometry.counts_per_wheel_rev = 6.0 * 7.0 * 48.0;
  runtime::FirmwareCycle cycle(cc);
  std::array<CanFrame, runtime::kMaxFramesOut> out{};
  auto status5 = [](std::uint8_t id, std::int32_t tacho) {
    CanFrame f;
    f.id = drivers::vesc::frame_id(drivers::vesc::kCmdStatus5, id);
    f.extended = true;
    f.dlc = 8;
    drivers::vesc::put_be32(f.data.data(), tacho);
    f.data[4] = 0x00;
    f.data[5] = 0xF0;  // V_in 24.0 V (x10, big-endian)
    return f;
  };
  const std::int64_t start = std::numeric_limits<std::int32_t>::max() - 30;
  for (std::uint64_t k = 0; k < 10; ++k) {
    const std::int32_t t_r = sim::wrap_counter32(start + static_cast<std::int64_t>(k) * 10);
    const std::int32_t t_l = sim::wrap_counter32(-start - static_cast<std::int64_t>(k) * 10);  // turning on the spot
    (void)cycle.process(k, std::vector<CanFrame>{status5(1, t_r), status5(2, t_l)}, out);
    EXPECT_TRUE(cycle.last().pose_fresh) << k;
  }
  // 90 steps per wheel in opposite directions: phi = r (dR - dL) / (2 b), P_0 still.
  const double dth = 90.0 / cc.odometry.counts_per_wheel_rev * 2.0 * kPi;
  EXPECT_NEAR(cycle.last().meas.phi_rad, cc.odometry.wheel_radius_m * 2.0 * dth / (2.0 * cc.odometry.half_track_m),
              1e-12);
}

// CiA 402 on odometry: the TPDO1 position actual value (0x6064, bytes 4..7) is the counter.
TEST(OdometryCycle, Cia402PositionActualIsTheCounter) {
  drivers::DriverConfig dc;
  dc.kind = ProfileKind::kCia402;
  drivers::DriverSet set(dc);
  drivers::RxContext ctx;
  proto::DecodeCounters decode;
  auto tpdo = [](std::uint32_t node, std::int32_t pos) {
    CanFrame f = hal::canopen::std_frame(hal::canopen::kCobTpdo1Base + node, 8);
    const auto u = static_cast<std::uint32_t>(pos);
    for (int i = 0; i < 4; ++i) f.data[4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(u >> (8 * i));
    return f;
  };
  std::int32_t c = 0;
  EXPECT_FALSE(set.position_counts(0, 0, c));  // nothing received yet
  const std::uint32_t right = dc.cia402.node_id[0];
  const std::uint32_t left = dc.cia402.node_id[1];
  EXPECT_TRUE(set.take(tpdo(right, std::numeric_limits<std::int32_t>::min() + 7), ctx, decode));
  EXPECT_TRUE(set.take(tpdo(left, -123456), ctx, decode));
  ASSERT_TRUE(set.position_counts(0, 0, c));
  EXPECT_EQ(c, std::numeric_limits<std::int32_t>::min() + 7);
  ASSERT_TRUE(set.position_counts(1, 0, c));
  EXPECT_EQ(c, -123456);
}

}  // namespace
}  // namespace wmr::localisation
