#include "firmware/supervisor/supervisor.hpp"

namespace wmr::supervisor {

namespace {

[[nodiscard]] bool stale(std::uint32_t age_cycles, std::uint32_t limit_cycles) { return age_cycles >= limit_cycles; }

constexpr FaultReason kReasonPriority[] = {
    FaultReason::kEStop,
    FaultReason::kNonFinite,
    FaultReason::kControllerError,
    FaultReason::kPlantLost,
    FaultReason::kBusOff,
    FaultReason::kE2EFailure,
    FaultReason::kDriverFault,
    FaultReason::kAppliedVoltageMismatch,
    FaultReason::kDriverNotOperational,
    FaultReason::kDriverStatusStale,
    FaultReason::kDriverHeartbeatStale,
    FaultReason::kPoseImplausible,
    FaultReason::kPoseQuality,
    FaultReason::kPoseStale,
    FaultReason::kOdometryPolarity,
};

// Highest-priority active reason.
[[nodiscard]] FaultReason highest(std::uint16_t active) {
  for (const FaultReason r : kReasonPriority) {
    if ((active & reason_bit(r)) != 0U) return r;
  }
  return FaultReason::kNone;
}

}  // namespace

SupervisorDecision Supervisor::update(const SupervisorInputs& in) {
  // EStop latch: an EStop always wins over a reset in the same cycle.
  if (in.estop_seen) {
    if (!estop_latched_) ++estops_seen_;
    estop_latched_ = true;
  } else if (in.reset_seen && estop_latched_) {
    estop_latched_ = false;
    ++resets_accepted_;
  }

  std::uint16_t active = 0;
  if (estop_latched_) active |= reason_bit(FaultReason::kEStop);
  if (in.non_finite) active |= reason_bit(FaultReason::kNonFinite);
  if (in.controller_error) active |= reason_bit(FaultReason::kControllerError);
  for (int d = 0; d < kDrivers; ++d) {
    const auto i = static_cast<std::size_t>(d);
    if (stale(in.status_age_cycles[i], config_.status_stale_cycles)) {
      active |= reason_bit(FaultReason::kDriverStatusStale);
    } else if ((in.driver_fault_bits[i] & kDriverFaultMask) != 0U) {
      // Fault bits are only believed while the status they came with is fresh.
      active |= reason_bit(FaultReason::kDriverFault);
    }
    if (stale(in.heartbeat_age_cycles[i], config_.heartbeat_stale_cycles)) {
      active |= reason_bit(FaultReason::kDriverHeartbeatStale);
    } else if (!in.driver_operational[i]) {
      active |= reason_bit(FaultReason::kDriverNotOperational);
    }
  }
  if (stale(in.pose_age_cycles, config_.pose_stale_cycles)) {
    active |= reason_bit(FaultReason::kPoseStale);
  } else if (in.pose_no_fix) {
    active |= reason_bit(FaultReason::kPoseQuality);
  }
  if (in.pose_implausible_run >= config_.pose_implausible_run_limit) {
    active |= reason_bit(FaultReason::kPoseImplausible);
  }
  if (in.plant_lost) active |= reason_bit(FaultReason::kPlantLost);
  if (in.bus_off) active |= reason_bit(FaultReason::kBusOff);
  if (in.applied_voltage_mismatch) active |= reason_bit(FaultReason::kAppliedVoltageMismatch);
  if (in.e2e_failure) active |= reason_bit(FaultReason::kE2EFailure);
  if (in.odometry_polarity) active |= reason_bit(FaultReason::kOdometryPolarity);

  SupervisorDecision d;
  d.active = active;
  d.reason = highest(active);
  d.drive_enabled = active == 0U;
  if (d.drive_enabled) ever_ok_ = true;
  if (estop_latched_) {
    d.state = SupervisorState::kEStop;
  } else if (d.drive_enabled) {
    d.state = SupervisorState::kRun;
  } else {
    d.state = ever_ok_ ? SupervisorState::kFault : SupervisorState::kInit;
  }
  d.estop_latched = estop_latched_;
  if (was_ok_ && !d.drive_enabled) ++fault_entries_;
  was_ok_ = d.drive_enabled;
  last_ = d;
  return d;
}

}  // namespace wmr::supervisor
