// Safety supervisor: independent of the controller, it decides once per cycle
// whether the motors may be driven. Pure logic, no clock, no bus: the runtime hands it the ages of
// the inputs in cycles, the driver fault bits and what the cycle saw (EStop, reset, non-finite values).
//
// Rules:
//  - pose older than pose_stale_cycles (judged by the DATA's age: receive timestamp or counter, not by
//    the cycle it was read in), a driver status or heartbeat older than its limit, a driver that is not
//    operational, a driver fault bit, a non-finite value anywhere, a run of physically impossible poses,
//    the plant lost (lockstep: no answer within the timeout), or an EStop
//    -> state FAULT with a reason, motors off (0 V, mode off);
//  - every fault but EStop clears as soon as the cause is gone (fresh data is back);
//  - EStop latches until an explicit reset frame (a reset in the same cycle as an EStop loses).
#pragma once

#include <array>
#include <cstdint>

namespace wmr::supervisor {

inline constexpr int kDrivers = 2;  // index 0 = right wheel (node 1), 1 = left wheel (node 2)

// Values as in hal/protocol/wmr.dbc (ControllerStatus.SupervisorState): they go out in telemetry.
// kInit: not yet run since start (no complete fresh input set seen); kRun: motors may be driven;
// kFault: a cause is active; kEStop: an EStop is latched (other causes may be active too).
enum class SupervisorState : std::uint8_t { kInit = 0, kRun = 1, kFault = 2, kEStop = 3 };

// Values as in hal/protocol/wmr.dbc (ControllerStatus.FaultReason, hal::protocol::FaultReasonWire).
// The reported reason is the highest-priority active cause; see kReasonPriority in supervisor.cpp:
// EStop, NonFinite, ControllerError, PlantLost, BusOff, E2EFailure, DriverFault, AppliedVoltageMismatch,
// DriverNotOperational, DriverStatusStale, HeartbeatStale, PoseImplausible, PoseQuality, PoseStale,
// OdometryPolarity (after the pose causes: a wheel whose odometry cannot be trusted is reported when nothing
// else is wrong).
enum class FaultReason : std::uint8_t {
  kNone = 0,
  kPoseStale = 1,                // no fresh pose (XY + heading pair) for pose_stale_cycles
  kDriverStatusStale = 2,        // no fresh MotorStatus from a driver for status_stale_cycles
  kDriverHeartbeatStale = 3,     // no heartbeat from a driver for heartbeat_stale_cycles
  kDriverFault = 4,              // a driver reported a fault bit (bits 0-6; bit 7 = watchdog, informational)
  kNonFinite = 5,                // NaN/Inf in a measurement, the controller output or the controller state
  kEStop = 6,                    // EStop frame seen, latched until an EStopReset frame
  kBusOff = 7,                   // the bus reports bus-off
  kPoseQuality = 8,              // the localisation reports "no fix" (quality 0)
  kControllerError = 9,          // the controller step returned an error status
  kDriverNotOperational = 10,    // a driver's heartbeat state is not "operational"
  kPoseImplausible = 11,         // pose_implausible_run_limit poses in a row implied an impossible speed
  kPlantLost = 12,               // lockstep: the plant did not answer Sync(k) within the lockstep timeout
  kAppliedVoltageMismatch = 13,  // MotorStatus.AppliedVoltage differs from the command (N cycles in a row)
  kE2EFailure = 14,              // a run of E2E-protected frames (pose, EStop, reset) failed their check
  kOdometryPolarity = 15,        // wheel odometry: a wheel's counter moves against its command (latched)
};

// Driver fault bits that stop the motors (bit 7, "watchdog tripped", is informational only).
inline constexpr std::uint8_t kDriverFaultMask = 0x7FU;

// Bit i of SupervisorDecision::active is set when FaultReason(i) is active (bit 0 unused).
[[nodiscard]] constexpr std::uint16_t reason_bit(FaultReason r) {
  return static_cast<std::uint16_t>(1U << static_cast<unsigned>(r));
}

[[nodiscard]] constexpr const char* to_string(FaultReason r) {
  switch (r) {
    case FaultReason::kNone:
      return "none";
    case FaultReason::kEStop:
      return "estop";
    case FaultReason::kNonFinite:
      return "non_finite";
    case FaultReason::kControllerError:
      return "controller_error";
    case FaultReason::kDriverFault:
      return "driver_fault";
    case FaultReason::kDriverNotOperational:
      return "driver_not_operational";
    case FaultReason::kDriverStatusStale:
      return "driver_status_stale";
    case FaultReason::kDriverHeartbeatStale:
      return "driver_heartbeat_stale";
    case FaultReason::kPoseStale:
      return "pose_stale";
    case FaultReason::kBusOff:
      return "bus_off";
    case FaultReason::kPoseQuality:
      return "pose_quality";
    case FaultReason::kPoseImplausible:
      return "pose_implausible";
    case FaultReason::kPlantLost:
      return "plant_lost";
    case FaultReason::kAppliedVoltageMismatch:
      return "applied_voltage_mismatch";
    case FaultReason::kE2EFailure:
      return "e2e_failure";
    case FaultReason::kOdometryPolarity:
      return "odometry_polarity";
  }
  return "unknown";
}

struct SupervisorConfig {
  // An input is stale when its age (cycles since it was last fresh; 0 = fresh this cycle) reaches
  // the limit. With 3, a pose stream that stops after cycle k-1 gives 0 V from cycle k+2 on, i.e.
  // within 3 cycles of the first missing sample.
  std::uint32_t pose_stale_cycles = 3;
  std::uint32_t status_stale_cycles = 3;
  // Heartbeats come every 100 ms (5 cycles at 50 Hz): three missed heartbeats = 15 cycles.
  std::uint32_t heartbeat_stale_cycles = 15;

  // Pose plausibility (FirmwareCycle): a pose is rejected (not used, counted) when the move from the last
  // accepted pose implies more than max_speed_mps (P_0) or max_yaw_rate_radps over the DATA's time
  // difference (+ one cycle: ages are whole cycles), beyond a fixed tolerance for noise and quantisation. Default derived from the paper's
  // robot (Tables I-II): a wheel at 24 V turns at most at the no-load speed u / k_b / n =
  // 24 / 0.02 / 48 = 25 rad/s, i.e. r * 25 = 2.5 m/s at the rim (r = 0.1 m); so |v_1| <= 2.5 m/s and
  // |v_2| <= 2 * 2.5 / (2b) = 8.33 rad/s (2b = 0.6 m). The limits are twice that (slip, transients,
  // model error), far below a spoofed jump of metres per cycle. The paper's scenarios start far from
  // the REFERENCE (Scenario 1: ~45 m from y_d) but the robot's own pose is continuous, so they never trip.
  double max_speed_mps = 5.0;
  double max_yaw_rate_radps = 16.7;
  double pose_jump_tolerance_m = 0.05;  // noise + 1 mm wire quantisation, per comparison
  double pose_jump_tolerance_rad = 0.1;
  std::uint32_t pose_implausible_run_limit = 3;  // that many rejected poses in a row: FAULT pose_implausible
};

// Whether a move of (dist_m, |dphi_rad|) over dt_s is physically possible for the configured robot.
[[nodiscard]] constexpr bool pose_move_plausible(const SupervisorConfig& c, double dist_m, double abs_dphi_rad,
                                                 double dt_s) {
  // Written so that NaN fails (every comparison with NaN is false).
  return dist_m <= c.max_speed_mps * dt_s + c.pose_jump_tolerance_m &&
         abs_dphi_rad <= c.max_yaw_rate_radps * dt_s + c.pose_jump_tolerance_rad;
}

// What the runtime observed in this cycle. Ages saturate (never wrap); "never seen" = kNeverSeen.
struct SupervisorInputs {
  static constexpr std::uint32_t kNeverSeen = 0xFFFFFFFFU;

  std::uint32_t pose_age_cycles = kNeverSeen;
  std::array<std::uint32_t, kDrivers> status_age_cycles{kNeverSeen, kNeverSeen};
  std::array<std::uint32_t, kDrivers> heartbeat_age_cycles{kNeverSeen, kNeverSeen};
  std::array<bool, kDrivers> driver_operational{false, false};  // last heartbeat state == operational
  std::array<std::uint8_t, kDrivers> driver_fault_bits{0, 0};   // from the last MotorStatus
  bool pose_no_fix = false;                                     // the last pose came with quality 0 ("no fix")
  std::uint32_t pose_implausible_run = 0;  // poses rejected as implausible in a row (0: last pose plausible)
  bool plant_lost = false;                 // lockstep: this cycle ran without the plant's answer (timeout)
  bool bus_off = false;                    // the bus is bus-off
  bool non_finite = false;                 // any NaN/Inf seen this cycle
  bool controller_error = false;           // the controller step failed this cycle
  bool estop_seen = false;                 // an EStop frame arrived this cycle
  bool reset_seen = false;                 // an explicit EStop-reset frame arrived this cycle
  bool applied_voltage_mismatch = false;   // a driver applies what was not commanded (firmware_cycle decides)
  bool e2e_failure = false;                // a protected stream is failing its E2E check (hal/protocol/e2e.hpp)
  bool odometry_polarity = false;          // wheel odometry: the start-up polarity check failed (latched by the cycle)
};

struct SupervisorDecision {
  SupervisorState state = SupervisorState::kInit;
  FaultReason reason = FaultReason::kPoseStale;
  std::uint16_t active = 0;    // every active cause (reason_bit), not only the reported one
  bool drive_enabled = false;  // true only in kRun: otherwise command 0 V, mode off, to both drivers
  bool estop_latched = false;
};

class Supervisor {
 public:
  Supervisor() = default;
  explicit Supervisor(const SupervisorConfig& config) : config_(config) {}

  // One decision per cycle.
  [[nodiscard]] SupervisorDecision update(const SupervisorInputs& in);

  [[nodiscard]] const SupervisorDecision& last() const { return last_; }
  [[nodiscard]] const SupervisorConfig& config() const { return config_; }
  [[nodiscard]] bool estop_latched() const { return estop_latched_; }
  // Counts only grow: transitions RUN -> not RUN, EStops seen, resets accepted.
  [[nodiscard]] std::uint32_t fault_entries() const { return fault_entries_; }
  [[nodiscard]] std::uint32_t estops_seen() const { return estops_seen_; }
  [[nodiscard]] std::uint32_t resets_accepted() const { return resets_accepted_; }

 private:
  SupervisorConfig config_{};
  SupervisorDecision last_{};
  bool estop_latched_ = false;
  bool was_ok_ = false;
  bool ever_ok_ = false;
  std::uint32_t fault_entries_ = 0;
  std::uint32_t estops_seen_ = 0;
  std::uint32_t resets_accepted_ = 0;
};

}  // namespace wmr::supervisor
