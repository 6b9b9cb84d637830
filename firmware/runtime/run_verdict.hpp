// How a run that went all the way ended, for the exit status (hal/util/exit_status.hpp): a run that never
// drove, or ended in a latched fault (one that does not clear by itself: a driver fault, a driver that is
// not operational, an applied-voltage mismatch, a failed odometry polarity check) or an unreset EStop, did
// not do what was asked
// (kExitNeverDrove). A fault that clears with fresh data (a stale pose or status) is not latched.
// One definition for wmr-firmware and the in-process lockstep pair (sim/node/inprocess_pair.hpp).
#pragma once

#include "firmware/runtime/firmware_cycle.hpp"

namespace wmr::runtime {

struct RunVerdict {
  bool never_drove = false;
  bool ended_faulted = false;
  [[nodiscard]] bool failed() const { return never_drove || ended_faulted; }
};

[[nodiscard]] inline RunVerdict run_verdict(const FirmwareCycle& cycle) {
  const supervisor::SupervisorState final_state = cycle.last().decision.state;
  const supervisor::FaultReason final_reason = cycle.last().decision.reason;
  const bool latched_reason =
      final_reason == supervisor::FaultReason::kDriverFault ||
      final_reason == supervisor::FaultReason::kDriverNotOperational ||
      final_reason == supervisor::FaultReason::kAppliedVoltageMismatch ||
      (cycle.last().decision.active & supervisor::reason_bit(supervisor::FaultReason::kOdometryPolarity)) != 0U;
  RunVerdict v;
  v.never_drove = cycle.counters().commands_enabled == 0;
  v.ended_faulted = final_state == supervisor::SupervisorState::kEStop ||
                    (final_state == supervisor::SupervisorState::kFault && latched_reason);
  return v;
}

}  // namespace wmr::runtime
