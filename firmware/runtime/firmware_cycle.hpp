// FirmwareCycle: one 50 Hz cycle of the firmware as a pure, clock-free function object.
//
//   std::size_t n = cycle.process(k, frames_in, frames_out, rx_now_ns);
//
// k is the cycle index (t_k = k * period_s is the trajectory time; in real time, skipped cycles still
// advance k). frames_in are the frames received since the previous cycle, in arrival order; the
// outgoing frames are written to frames_out (at most kMaxFramesOut) and their count returned:
//   [0..n) the driver profile's frames (native: MotorCommand right 0x201, left 0x202; see
//   firmware/drivers/driver_profile.hpp), then ControllerStatus (0x380), ControllerErrors (0x381)
//   (telemetry: when config.telemetry)
// One cycle: decode every frame (rejects counted, never fatal; the drivers' frames by the configured
// driver profile, firmware/drivers/) -> the DATA's age of every input -> pose plausibility -> step the
// controller when a usable pose exists -> the supervisor decides (driver health from the profile; not
// driving before the profile is ready()) -> the profile encodes the command (|u| <= 24 V, 1 mV; or off)
// -> telemetry.
//
// Freshness is the age of the data, not the cycle it was read in. Each input gets a data cycle index
//   k_data = k - age_cycles, age_cycles = floor((rx_now_ns - frame.timestamp_ns) / period)
// when rx_now_ns != 0 and the frame carries a receive timestamp (real time: both on CLOCK_REALTIME);
// otherwise, when config.counters_track_k (lockstep: the emulator's pose and status counters are k mod 256),
//   age_cycles = (k - counter) mod 256;
// otherwise 0 (the cycle of arrival: replay of a real-time recording, tests). An input's age in cycle k'
// is k' - k_data; a pose whose data is older than the stale limit on arrival is a pose_stale fault in
// that very cycle and never steps the controller.
//
// Pose plausibility: a pose pair that moved further from the last accepted pose than the robot can
// (SupervisorConfig::max_speed_mps / max_yaw_rate_radps over the data's time difference) is rejected and
// counted; pose_implausible_run_limit of them in a row is a pose_implausible fault (cleared by the next
// plausible pose). The first pose ever is accepted as is (nothing to compare with).
//
// Deterministic: the same (k, frames with their timestamps, rx_now_ns, loop telemetry) sequence gives the
// same outgoing frames, whatever the clock (real time, lockstep, or wmr-replay --through-firmware, which
// calls process(k, frames, out) with rx_now_ns = 0 and so ignores timestamps). No heap.
//
// Safety frames (hal/protocol/e2e.hpp): PoseXY/PoseHeading are used only when their E2E CRC and alive
// counter check out (one e2e::Receiver per stream, time = k); EStop acts on any valid CRC, EStopReset needs a
// valid CRC, a counter other than the last accepted reset's and the nonce of the current EStop challenge
// (ResetChallenge, published every cycle while an EStop is latched; a fresh nonce for every latch and after
// every accepted reset); a stream failing its check 3 frames in a row is FaultReason 14 until it recovers
// (e2e.hpp: good frames, or a second without failures). Each MotorStatus (StatusCounter c) is compared with the command of cycle c-1
// (kCommandHistory, kAppliedTolerance_V): kAppliedMismatchStatuses mismatches in a row are FaultReason 13.
//
// Pose source odometry (config.pose_source): PoseXY/PoseHeading frames are counted and ignored; the pose
// is the wheel odometry of the profile's position counters (DriverSet::position_counts), updated in every
// cycle in which BOTH wheels' position data is newer than the last sample used; its data cycle index is
// the older of the two wheels' (so a missing or stale wheel frame makes the pose stale by the same rule,
// pose_stale_cycles), and it passes to the controller as y = h(q) (Eq. 49) exactly as an external pose does.
// Each interval also feeds the start-up polarity check (wheel_odometry.hpp PolarityCheck: the previous
// cycle's command against the wheel increments it produced); a wheel it suspects is latched as the
// supervisor fault odometry_polarity: motors off until restart.
//
// Controller policy: the controller is stepped only with a usable pose (age below the stale limit: a
// pose one or two cycles old is held, zero-order); whenever the supervisor did not allow driving in the
// previous cycle, the controller is reset first as CycleConfig::controller_reset says ([supervisor]
// controller_reset: full | observer | none, control::ControllerReset), so with `observer` (the default)
// tracking resumes from a fresh observer (Section 3.1 initial conditions) and the learnt theta_hat when a
// fault clears. The first cycle is such a cycle (kInit).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware/control/tracking_controller.hpp"
#include "firmware/drivers/driver_set.hpp"
#include "firmware/localisation/wheel_odometry.hpp"
#include "firmware/runtime/pose_wire.hpp"
#include "firmware/supervisor/supervisor.hpp"
#include "hal/can/can_frame.hpp"
#include "hal/protocol/e2e.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace wmr::runtime {

// The driver profile's frames (firmware/drivers/driver_profile.hpp: native 2, vesc 2, more during a
// start-up) + ControllerStatus + ControllerErrors.
inline constexpr std::size_t kTelemetryFrames = 2;
inline constexpr std::size_t kMaxFramesOut = drivers::kMaxDriverFramesOut + kTelemetryFrames;

// Applied-voltage check (native profile, FaultReason 13): see firmware/drivers/native_profile.hpp.
using drivers::kAppliedMismatchStatuses;
using drivers::kAppliedTolerance_V;
using drivers::kCommandHistory;

struct CycleConfig {
  control::ControllerConfig controller{};
  supervisor::SupervisorConfig supervisor{};
  control::ControllerReset controller_reset = control::ControllerReset::kObserver;  // after a control gap
  double period_s = 0.02;                                                           // 50 Hz
  bool telemetry = true;  // emit ControllerStatus + ControllerErrors each cycle
  // Lockstep: the emulator's PoseXY/PoseHeading and MotorStatus counters are k mod 256, so (k - counter)
  // mod 256 is the data's age in cycles (used when frames carry no receive timestamp or rx_now_ns is 0).
  bool counters_track_k = false;
  // The motor drivers' protocol (firmware/drivers/): native (wmr.dbc, the default), vesc, cia402.
  drivers::DriverConfig drivers{};
  // The seed of the EStop challenge nonces (ResetChallenge): wmr-firmware draws it from the OS at start-up
  // (getrandom), so a reset recorded in another run never carries a valid nonce; tests and replays pass
  // their own. The nonces are a pure function of (seed, latch number): the cycle stays deterministic.
  std::uint64_t reset_nonce_seed = 0;
  // Where the pose comes from: PoseXY/PoseHeading frames (external, the default) or wheel odometry from the
  // profile's position feedback (firmware/localisation/wheel_odometry.hpp; docs/localisation.md).
  localisation::PoseSource pose_source = localisation::PoseSource::kExternal;
  localisation::OdometryParams odometry{};
};

// What the loop hands to the cycle: its statistics for the telemetry frame (zero in lockstep/replay) and
// the bus state (a bus-off bus is a supervisor fault).
struct LoopTelemetry {
  std::uint64_t missed_cycles = 0;
  std::int64_t exec_time_max_ns = 0;
  std::int64_t period_jitter_max_ns = 0;
  bool bus_off = false;
  bool plant_lost = false;  // lockstep: this cycle's wait for the plant's answer timed out
};

// Counters that only grow.
struct CycleCounters {
  std::uint64_t cycles = 0;
  std::uint64_t frames_in = 0;
  std::uint64_t frames_dropped = 0;                 // more frames than the caller could hand over (set by the loop)
  std::uint64_t frames_unknown = 0;                 // ids that are not part of the protocol or not for the firmware
  std::uint64_t pose_pairs = 0;                     // complete fresh (PoseXY, PoseHeading) pairs
  std::uint64_t pose_counter_gaps = 0;              // pose counters that skipped values (lost samples)
  std::uint64_t pose_stale_on_arrival = 0;          // pose pairs whose data was already >= the stale limit old
  std::uint64_t pose_out_of_order = 0;              // pose pairs older than the pose already held (ignored)
  std::uint64_t pose_implausible = 0;               // pose pairs rejected: impossible speed / yaw rate
  std::uint64_t plant_lost_cycles = 0;              // cycles run without the plant's answer (lockstep timeouts)
  std::uint64_t odometry_samples = 0;               // odometry: cycles with new position data of both wheels
  std::uint64_t pose_frames_ignored = 0;            // odometry: PoseXY/PoseHeading frames received and not used
  localisation::PolarityCheck odometry_polarity{};  // odometry: wheel motion with / against the command
  // odometry: the wheels whose polarity check failed (latched: supervisor fault odometry_polarity) and the
  // cycle it failed in (the first wheel's).
  std::array<bool, 2> odometry_polarity_fault{false, false};
  std::uint64_t odometry_polarity_fault_k = 0;
  std::uint64_t controller_steps = 0;
  std::uint64_t controller_errors = 0;
  std::uint64_t controller_resets = 0;
  std::uint64_t encode_errors = 0;
  std::uint64_t commands_enabled = 0;  // cycles with mode voltage
  std::uint64_t estops = 0;
  std::uint64_t resets = 0;
  std::uint64_t resets_rejected = 0;       // EStopReset with the counter of the last accepted reset
  std::uint64_t resets_wrong_nonce = 0;    // EStopReset whose nonce is not the published challenge's (replays)
  std::uint64_t applied_checks = 0;        // MotorStatus compared with the command of its cycle
  std::uint64_t applied_mismatches = 0;    // ... and found more than kAppliedTolerance_V apart
  hal::protocol::DecodeCounters decode{};  // rejects: wrong format / DLC / out of range / bad CRC
  drivers::DriverCounters drivers{};       // the driver profile's own counters (copied each cycle)
  // E2E checks of the protected streams the firmware receives (hal/protocol/e2e.hpp).
  hal::protocol::e2e::Counters e2e_pose_xy{};
  hal::protocol::e2e::Counters e2e_pose_heading{};
  hal::protocol::e2e::Counters e2e_estop{};
  hal::protocol::e2e::Counters e2e_reset{};
};

// What one cycle saw and did: the firmware's view for logs and tests.
struct CycleRecord {
  std::uint64_t k = 0;
  double t_s = 0.0;
  bool pose_fresh = false;
  bool stepped = false;
  std::uint32_t pose_age_cycles = 0;  // age of the pose's DATA (see the file comment)
  std::uint32_t pose_implausible_run = 0;
  control::Measurement meas{};    // y rebuilt from the pose (Eq. 49), phi
  control::ControlOutput ctrl{};  // valid when stepped and step == kOk
  control::StepStatus step = control::StepStatus::kOk;
  supervisor::SupervisorDecision decision{};
  control::Vec2 u_cmd_V = control::Vec2::Zero();  // what went on the wire (after saturation and 1 mV rounding)
  hal::protocol::MotorMode mode = hal::protocol::MotorMode::kOff;
  std::array<std::uint8_t, 2> driver_fault_bits{0, 0};
  std::array<double, 2> applied_voltage_V{0.0, 0.0};  // last MotorStatus
};

class FirmwareCycle {
 public:
  explicit FirmwareCycle(const CycleConfig& config);

  // One cycle (see the file comment). frames_out must hold kMaxFramesOut frames (fewer: truncated,
  // counted as encode errors). rx_now_ns: the time, on the clock of the frames' receive timestamps, at
  // which the frames were drained (0: none; ages then come from counters or the cycle of arrival).
  [[nodiscard]] std::size_t process(std::uint64_t k, std::span<const hal::CanFrame> frames_in,
                                    std::span<hal::CanFrame> frames_out, std::int64_t rx_now_ns = 0);

  void set_loop_telemetry(const LoopTelemetry& t) { loop_ = t; }
  // While an EStop is latched (after the last process()): the challenge an EStopReset must answer, which the
  // loop sends after the cycle's frames. false when no EStop is latched (nothing to send).
  [[nodiscard]] bool reset_challenge(hal::protocol::ResetChallenge& out) const;
  void note_frames_dropped(std::uint64_t n) { counters_.frames_dropped += n; }

  [[nodiscard]] const CycleRecord& last() const { return record_; }
  [[nodiscard]] const CycleCounters& counters() const { return counters_; }
  [[nodiscard]] const CycleConfig& config() const { return config_; }
  [[nodiscard]] const supervisor::Supervisor& supervisor() const { return supervisor_; }
  // The configured driver profile: the loop asks it whether the lockstep answer is complete
  // (answer_bits/answer_mask) and for the shut-down frames on every way out.
  [[nodiscard]] const drivers::DriverSet& drivers() const { return drivers_; }

 private:
  void take(const hal::CanFrame& f, std::uint64_t k, bool& estop, bool& reset);
  void take_pose(std::uint64_t k);
  // Odometry: a new pose when both wheels' position data is newer than the last sample's.
  void take_odometry(std::uint64_t k);
  // The data cycle index of a frame received in cycle k (see the file comment).
  [[nodiscard]] std::int64_t data_k(const hal::CanFrame& f, bool has_counter, std::uint8_t counter) const {
    return rx_ctx_.data_k(f, has_counter, counter);
  }
  [[nodiscard]] static std::uint32_t age(bool seen, std::int64_t seen_k, std::uint64_t k) {
    return drivers::age_cycles(seen, seen_k, k);
  }

  CycleConfig config_;
  std::int64_t period_ns_ = 0;  // config_.period_s in ns, for data ages from receive timestamps
  control::TrackingController controller_;
  supervisor::Supervisor supervisor_;
  CycleCounters counters_{};
  CycleRecord record_{};
  LoopTelemetry loop_{};
  bool prev_enabled_ = false;
  drivers::RxContext rx_ctx_{};  // how this cycle's frames are dated (k, rx_now, period, counters)
  drivers::DriverSet drivers_;

  // Pose assembly: the latest PoseXY and PoseHeading, paired by counter.
  bool xy_valid_ = false;
  hal::protocol::PoseXY xy_{};
  std::int64_t xy_k_ = 0;
  bool heading_valid_ = false;
  hal::protocol::PoseHeading heading_{};
  std::int64_t heading_k_ = 0;
  bool pose_seen_ = false;
  std::int64_t pose_k_ = 0;  // data cycle index of the accepted pose
  WirePose pose_wire_{};     // the accepted pose as decoded (for the plausibility check)
  std::uint32_t implausible_run_ = 0;
  bool pose_counter_valid_ = false;
  std::uint8_t pose_counter_ = 0;
  bool pose_no_fix_ = false;
  control::Measurement pose_meas_{};
  localisation::WheelOdometry odometry_;
  std::array<double, 2> last_u_cmd_V_{0.0, 0.0};  // what went on the wire in the previous cycle

  // E2E receivers, one per protected stream, and the command history for the applied-voltage check.
  // The pose streams follow a localisation node that stalled and resumed with another counter after
  // kPoseResyncQuietCycles cycles without a used pose (e2e::Config::resync_after_quiet_periods); the EStop
  // streams are never re-synchronised by a frame.
  static constexpr std::uint32_t kPoseResyncQuietCycles = 5;
  static constexpr hal::protocol::e2e::Config pose_e2e_config() {
    hal::protocol::e2e::Config c;
    c.resync_after_quiet_periods = kPoseResyncQuietCycles;
    return c;
  }
  hal::protocol::e2e::Receiver rx_pose_xy_{pose_e2e_config()};
  hal::protocol::e2e::Receiver rx_pose_heading_{pose_e2e_config()};
  hal::protocol::e2e::Receiver rx_estop_{};
  hal::protocol::e2e::Receiver rx_reset_{};
  bool reset_seen_ = false;
  std::uint8_t last_reset_counter_ = 0;
  // EStop challenge: the nonce of the current latch (nonce_epoch_ counts latches and accepted resets).
  std::uint64_t nonce_epoch_ = 0;
  std::uint32_t nonce_ = 0;
  bool was_latched_ = false;
};

}  // namespace wmr::runtime
