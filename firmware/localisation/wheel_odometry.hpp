// Wheel odometry: the robot's pose from the motor drivers' own position feedback, for robots without an
// external localisation system ([localisation] source = odometry; docs/localisation.md).
//
//   WheelOdometry odo(params);
//   odo.update(right_counts, left_counts);   // one sample of both wheels' raw position counters
//   const OdometryPose p = odo.pose();        // P_0 and phi, as an external PoseXY/PoseHeading would give
//
// Counters: each driver reports a signed 32-bit position counter (native MotorStatus EncoderTicks, VESC
// STATUS_5 tachometer, CiA 402 0x6064 position actual value) that wraps around modulo 2^32. The increment
// of one sample is the difference taken modulo 2^32 as a signed 32-bit number, so a wrap between two
// samples costs nothing as long as a wheel turns less than 2^31 counts between them.
// Conversion: wheel angle increment = polarity * increment_counts * 2 pi / counts_per_wheel_rev, where
// counts_per_wheel_rev is the profile's (counts_per_wheel_rev() below).
// Kinematics (Eq. 1, with the wheel rates of Eq. 48: v = r (w_R + w_L) / 2, omega = r (w_R - w_L) / (2 b)):
// over one sample interval the wheel increments give the arc length ds and the heading change dphi; the
// unicycle moving with constant v and omega over the interval moves exactly by
//   dx = ds sinc(dphi / 2) cos(phi + dphi / 2),  dy = ds sinc(dphi / 2) sin(phi + dphi / 2),  phi += dphi
// (sinc(h) = sin(h) / h, its series below kSincSeriesBelow_rad), whatever the interval's length: a lost
// sample only lengthens the next interval. The heading is not wrapped (as the external pose's).
// The first sample sets the counters' reference; the pose is then the configured initial pose.
//
// Robot code: header-only, no heap, no exceptions; deterministic (the same counter sequence gives the same
// pose bit for bit, in the firmware, in wmr-sim and in the tests).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "firmware/control/types.hpp"
#include "firmware/drivers/driver_profile.hpp"

namespace wmr::localisation {

// [localisation] source: where the controller's pose comes from.
enum class PoseSource : std::uint8_t {
  kExternal = 0,  // PoseXY 0x300 / PoseHeading 0x301 from a localisation node (the paper's setting)
  kOdometry = 1,  // wheel odometry from the drivers' position feedback (this file)
};
[[nodiscard]] constexpr const char* to_string(PoseSource s) {
  return s == PoseSource::kOdometry ? "odometry" : "external";
}

// [localisation] right_polarity / left_polarity: whether a wheel's counter counts up when the wheel turns
// forwards (normal) or down (inverted, e.g. a mirrored motor that the driver does not invert itself).
enum class WheelPolarity : std::uint8_t { kNormal = 0, kInverted = 1 };

inline constexpr double kVescStepsPerElectricalRev = 6.0;  // VESC tachometer: 6 steps per electrical revolution

// What the counters mean, per profile (the [localisation] and [drivers] keys, configs/README.md).
struct CounterScaling {
  double encoder_counts_per_rev = 4096.0;     // native: EncoderTicks per motor revolution
  double gear_ratio = 48.0;                   // native, vesc: motor revolutions per wheel revolution
  double vesc_pole_pairs = 7.0;               // vesc: motor pole pairs
  double cia402_increments_per_rev = 4096.0;  // cia402: 0x6064 increments per motor revolution
  double cia402_gear_ratio = 48.0;            // cia402: [drivers] cia402_gear_ratio
};

// Counts of the profile's position counter per wheel revolution.
[[nodiscard]] constexpr double counts_per_wheel_rev(drivers::ProfileKind kind, const CounterScaling& s) {
  switch (kind) {
    case drivers::ProfileKind::kNative:
      return s.encoder_counts_per_rev * s.gear_ratio;
    case drivers::ProfileKind::kVesc:
      return kVescStepsPerElectricalRev * s.vesc_pole_pairs * s.gear_ratio;
    case drivers::ProfileKind::kCia402:
      return s.cia402_increments_per_rev * s.cia402_gear_ratio;
  }
  return s.encoder_counts_per_rev * s.gear_ratio;
}

struct OdometryParams {
  double wheel_radius_m = 0.1;  // r (the controller's view, [robot])
  double half_track_m = 0.3;    // b
  double counts_per_wheel_rev = 4096.0 * 48.0;
  std::array<WheelPolarity, drivers::kWheels> polarity{WheelPolarity::kNormal, WheelPolarity::kNormal};
  double initial_x0_m = 0.0;  // P_0 and heading at the first sample ([localisation] initial_*)
  double initial_y0_m = 0.0;
  double initial_phi_rad = 0.0;
};

struct OdometryPose {
  double x0_m = 0.0;
  double y0_m = 0.0;
  double phi_rad = 0.0;
};

// The counter increment from `before` to `now`, modulo 2^32, as a signed number.
[[nodiscard]] constexpr std::int32_t counter_delta(std::int32_t now, std::int32_t before) {
  const std::uint32_t d = static_cast<std::uint32_t>(now) - static_cast<std::uint32_t>(before);
  return static_cast<std::int32_t>(d);  // two's complement (C++20)
}

inline constexpr double kSincSeriesBelow_rad = 1e-4;  // |h| below: sinc(h) = 1 - h^2/6 (error < h^4/120)

[[nodiscard]] inline double sinc(double h_rad) {
  return std::fabs(h_rad) < kSincSeriesBelow_rad ? 1.0 - h_rad * h_rad / 6.0 : std::sin(h_rad) / h_rad;
}

// Start-up polarity check: a wheel's counter that moves AGAINST the command over the interval
// (|u| >= min_V) in at least suspect_samples samples, and more than kPolaritySuspectRatio times as often as
// with it, has the wrong polarity ([localisation] *_polarity, or the wiring): a driven wheel mostly turns
// the way it is pushed; braking and reversal transients are the minority. The check decides within the
// first window_samples informative samples of each wheel (|u| above min_V, the counter moved): a wheel that
// passed them is never suspected later (a wheel held back by an obstacle in the middle of a run is not a
// polarity error). FirmwareCycle latches a suspect wheel as the supervisor fault odometry_polarity (motors
// off until restart; wmr-firmware exits 4).
// The thresholds are times, so that the check means the same at every loop rate (a transient against the
// command lasts as many seconds at 500 Hz as at 50 Hz, ten times the samples): at least
// kPolaritySuspect_s against the command within the first kPolarityWindow_s of informative motion, never
// fewer samples than kPolaritySuspectSamples / kPolarityCheckWindowSamples (the 50 Hz values). min_V is
// kPolarityCheckMin_V, or kPolarityMinFractionOfLimit of a lower command limit (a robot limited below 2 V is
// still checked).
inline constexpr double kPolarityCheckMin_V = 2.0;
inline constexpr double kPolarityMinFractionOfLimit = 0.5;
inline constexpr double kPolaritySuspect_s = 0.5;
inline constexpr double kPolarityWindow_s = 5.0;
inline constexpr std::uint32_t kPolaritySuspectSamples = 25;
inline constexpr std::uint32_t kPolaritySuspectRatio = 4;
inline constexpr std::uint32_t kPolarityCheckWindowSamples = 250;

struct PolarityCheckParams {
  double min_V = kPolarityCheckMin_V;
  std::uint32_t suspect_samples = kPolaritySuspectSamples;
  std::uint32_t window_samples = kPolarityCheckWindowSamples;
};

// The thresholds for a loop of period_s and a command limit (0: none).
[[nodiscard]] inline PolarityCheckParams polarity_check_params(double period_s, double command_limit_V) {
  PolarityCheckParams p;
  if (period_s > 0.0) {
    const auto samples = [period_s](double t_s, std::uint32_t at_least) {
      const long n = std::lround(t_s / period_s);
      return n > static_cast<long>(at_least) ? static_cast<std::uint32_t>(n) : at_least;
    };
    p.suspect_samples = samples(kPolaritySuspect_s, kPolaritySuspectSamples);
    p.window_samples = samples(kPolarityWindow_s, kPolarityCheckWindowSamples);
  }
  if (command_limit_V > 0.0 && kPolarityMinFractionOfLimit * command_limit_V < p.min_V) {
    p.min_V = kPolarityMinFractionOfLimit * command_limit_V;
  }
  return p;
}

struct PolarityCheck {
  PolarityCheckParams params{};
  std::array<std::uint32_t, 2> with_command{0, 0};
  std::array<std::uint32_t, 2> against_command{0, 0};
  // One interval: the command that was applied over it (u_V) and the wheel increments it produced.
  std::array<bool, 2> passed{false, false};  // the window is over without a suspicion: never suspected again
  void add(const std::array<double, 2>& u_V, const std::array<double, 2>& dtheta_rad) {
    for (std::size_t i = 0; i < 2; ++i) {
      if (passed[i] || std::fabs(u_V[i]) < params.min_V || dtheta_rad[i] == 0.0) continue;
      if ((u_V[i] > 0.0) == (dtheta_rad[i] > 0.0)) {
        ++with_command[i];
      } else {
        ++against_command[i];
      }
      if (!suspect(i) && with_command[i] + against_command[i] >= params.window_samples) passed[i] = true;
    }
  }
  [[nodiscard]] bool suspect(std::size_t wheel) const {
    return !passed[wheel] && against_command[wheel] >= params.suspect_samples &&
           against_command[wheel] > kPolaritySuspectRatio * with_command[wheel];
  }
};

class WheelOdometry {
 public:
  explicit WheelOdometry(const OdometryParams& p = OdometryParams{}) : params_(p) { restart(); }

  // Forget the reference: the next sample starts again at the initial pose.
  void restart() {
    have_reference_ = false;
    pose_ = OdometryPose{params_.initial_x0_m, params_.initial_y0_m, params_.initial_phi_rad};
    samples_ = 0;
    last_dtheta_rad_ = {0.0, 0.0};
  }

  // One sample of both wheels' raw counters (right, left).
  void update(std::int32_t right_counts, std::int32_t left_counts) {
    ++samples_;
    if (!have_reference_) {
      have_reference_ = true;
      last_ = {right_counts, left_counts};
      return;
    }
    const std::array<std::int32_t, 2> now{right_counts, left_counts};
    std::array<double, 2> dtheta_rad{0.0, 0.0};
    for (std::size_t i = 0; i < 2; ++i) {
      const double sign = params_.polarity[i] == WheelPolarity::kInverted ? -1.0 : 1.0;
      dtheta_rad[i] = sign * static_cast<double>(counter_delta(now[i], last_[i])) * (2.0 * std::numbers::pi) /
                      params_.counts_per_wheel_rev;
    }
    last_ = now;
    last_dtheta_rad_ = dtheta_rad;
    // Eq. 48 rows (X1): v = r (w_R + w_L) / 2, omega = r (w_R - w_L) / (2 b), integrated over the interval.
    const double ds_m = params_.wheel_radius_m * (dtheta_rad[0] + dtheta_rad[1]) / 2.0;
    const double dphi_rad = params_.wheel_radius_m * (dtheta_rad[0] - dtheta_rad[1]) / (2.0 * params_.half_track_m);
    // Eq. 1 integrated exactly for constant v, omega over the interval.
    const double half_rad = dphi_rad / 2.0;
    const double chord_m = ds_m * sinc(half_rad);
    const double mid_rad = pose_.phi_rad + half_rad;
    pose_.x0_m += chord_m * std::cos(mid_rad);
    pose_.y0_m += chord_m * std::sin(mid_rad);
    pose_.phi_rad += dphi_rad;
  }

  [[nodiscard]] bool valid() const { return have_reference_; }
  [[nodiscard]] const OdometryPose& pose() const { return pose_; }
  [[nodiscard]] std::uint64_t samples() const { return samples_; }
  [[nodiscard]] const OdometryParams& params() const { return params_; }
  // The wheel angle increments (rad, polarity applied) of the last update (0 for the first sample).
  [[nodiscard]] const std::array<double, 2>& last_increment_rad() const { return last_dtheta_rad_; }

 private:
  OdometryParams params_;
  bool have_reference_ = false;
  std::array<std::int32_t, 2> last_{0, 0};
  std::array<double, 2> last_dtheta_rad_{0.0, 0.0};
  OdometryPose pose_{};
  std::uint64_t samples_ = 0;
};

}  // namespace wmr::localisation
