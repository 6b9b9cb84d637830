// Safety supervisor (issue 4, part 3): independent of the controller, it decides once per cycle
// whether the motors may be driven. Pure logic, no clock, no bus: the runtime hands it the ages of
// the inputs in cycles, the driver fault bits and what the cycle saw (EStop, reset, non-finite values).
//
// Rules (design.md, "Data flow"):
//  - pose older than pose_stale_cycles, a driver status or heartbeat older than its limit, a driver
//    that is not operational, a driver fault bit, a non-finite value anywhere, or an EStop
//    -> state FAULT with a reason, motors off (0 V, mode off);
//  - every fault but EStop clears as soon as the cause is gone (fresh data is back);
//  - EStop latches until an explicit reset frame (a reset in the same cycle as an EStop loses).
#pragma once

#include <array>
#include <cstdint>

namespace wmr::supervisor {

inline constexpr int kDrivers = 2;  // index 0 = right wheel (node 1), 1 = left wheel (node 2)

enum class SupervisorState : std::uint8_t { kOk = 0, kFault = 1 };

// The reported reason is the highest-priority active cause, in this order (EStop first).
enum class FaultReason : std::uint8_t {
  kNone = 0,
  kEStop = 1,             // EStop frame seen, latched until reset
  kNonFinite = 2,         // NaN/Inf in a measurement, the controller output or the controller state
  kControllerError = 3,   // the controller step returned an error status
  kDriverFault = 4,       // a driver reported a non-zero fault byte
  kDriverNotOperational = 5,  // a driver's heartbeat state is not "operational"
  kDriverStatusStale = 6,     // no fresh MotorStatus from a driver for status_stale_cycles
  kDriverHeartbeatStale = 7,  // no heartbeat from a driver for heartbeat_stale_cycles
  kPoseStale = 8,             // no fresh pose (XY + heading pair) for pose_stale_cycles
};

// Bit i of SupervisorDecision::active is set when FaultReason(i) is active (bit 0 unused).
[[nodiscard]] constexpr std::uint16_t reason_bit(FaultReason r) {
  return static_cast<std::uint16_t>(1U << static_cast<unsigned>(r));
}

[[nodiscard]] constexpr const char* to_string(FaultReason r) {
  switch (r) {
    case FaultReason::kNone: return "none";
    case FaultReason::kEStop: return "estop";
    case FaultReason::kNonFinite: return "non_finite";
    case FaultReason::kControllerError: return "controller_error";
    case FaultReason::kDriverFault: return "driver_fault";
    case FaultReason::kDriverNotOperational: return "driver_not_operational";
    case FaultReason::kDriverStatusStale: return "driver_status_stale";
    case FaultReason::kDriverHeartbeatStale: return "driver_heartbeat_stale";
    case FaultReason::kPoseStale: return "pose_stale";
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
};

// What the runtime observed in this cycle. Ages saturate (never wrap); "never seen" = kNeverSeen.
struct SupervisorInputs {
  static constexpr std::uint32_t kNeverSeen = 0xFFFFFFFFU;

  std::uint32_t pose_age_cycles = kNeverSeen;
  std::array<std::uint32_t, kDrivers> status_age_cycles{kNeverSeen, kNeverSeen};
  std::array<std::uint32_t, kDrivers> heartbeat_age_cycles{kNeverSeen, kNeverSeen};
  std::array<bool, kDrivers> driver_operational{false, false};  // last heartbeat state == operational
  std::array<std::uint8_t, kDrivers> driver_fault_bits{0, 0};   // from the last MotorStatus
  bool non_finite = false;        // any NaN/Inf seen this cycle
  bool controller_error = false;  // the controller step failed this cycle
  bool estop_seen = false;        // an EStop frame arrived this cycle
  bool reset_seen = false;        // an explicit EStop-reset frame arrived this cycle
};

struct SupervisorDecision {
  SupervisorState state = SupervisorState::kFault;
  FaultReason reason = FaultReason::kPoseStale;
  std::uint16_t active = 0;     // every active cause (reason_bit), not only the reported one
  bool drive_enabled = false;   // true only in kOk: otherwise command 0 V, mode off, to both drivers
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
  // Counts only grow: transitions OK -> FAULT, EStops seen, resets accepted.
  [[nodiscard]] std::uint32_t fault_entries() const { return fault_entries_; }
  [[nodiscard]] std::uint32_t estops_seen() const { return estops_seen_; }
  [[nodiscard]] std::uint32_t resets_accepted() const { return resets_accepted_; }

 private:
  SupervisorConfig config_{};
  SupervisorDecision last_{};
  bool estop_latched_ = false;
  bool was_ok_ = false;
  std::uint32_t fault_entries_ = 0;
  std::uint32_t estops_seen_ = 0;
  std::uint32_t resets_accepted_ = 0;
};

}  // namespace wmr::supervisor
