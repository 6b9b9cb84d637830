// The cia402 driver profile: the firmware as CANopen master (NMT master, SYNC producer, SDO client) of two
// CiA 402 drives in cyclic synchronous torque mode. The contract is driver_profile.hpp's. Services: the SDO
// client and the configuration table (cia402_sdo_client.hpp), the CiA 402 walk (cia402_walk.hpp), the NMT
// master (cia402_nmt_master.hpp), heartbeat producer times and consumer (cia402_heartbeat.hpp), the EMCY
// consumer (cia402_emcy.hpp); the start-up sequence and the supervision here.
//
// Start-up, per drive (both in parallel, one frame per drive and cycle, every step with a timeout in cycles
// derived from the loop period):
//   1. NMT reset communication (0x82) to the node: the drive's communication objects go back to their
//      defaults and it sends its boot-up (0x700+n, 0x00), so the start order of master and drives is free.
//   2. wait for the boot-up or any heartbeat (boot_timeout_s: fault kNeverBooted);
//   3. the kCia402SdoSteps expedited SDOs of cia402_configuration(), one outstanding at a time (sdo_timeout_s:
//      kSdoTimeout; an abort: kSdoAbort with index, subindex and abort code): 0x1019 written and read back
//      (kSyncConfig), 0x1000 (profile 402, else kWrongDevice), 0x6076 rated torque (> 0), RPDO2-4 / TPDO2-4
//      disabled, 0x6060 = 10, RPDO1 (0x6040 + 0x6071) and TPDO1 (0x6041 + 0x6077 + 0x6064) remapped, 0x6072,
//      0x1017 / 0x1016:1 (heartbeat_times(): 5 and 3 loop periods in ms; the firmware's heartbeat goes out
//      every cycle), 0x6007;
//   4. NMT start (0x01); the first TPDO1 shows the CiA 402 state (pdo_timeout: kNoPdo);
//   5. the controlword walk by RPDO1 (cia402_walk) until Operation enabled with 0x0F sent (at most
//      kMaxFaultResets fault resets: kFaultResetFailed; walk_timeout_s: kWalkTimeout).
// Cycle (ready): RPDO1 = controlword 0x0F (enable) or 0x07 (disable operation: not driving) + target torque
//   tau_motor = torque_per_volt_Nm_per_V * u_a / gear_ratio  (the wheel torque the paper's actuator gives
//   per volt at stall, Table II ka1, seen at the motor through the gearbox), in per mille of the drive's
//   rated torque 0x6076, rounded, clamped to +-max_torque_permille (0x6072) and int16. 0 when not enabled.
//   TPDO1 in: statusword, torque actual (-> applied_V, the voltage equivalent), position actual.
// Faults (latched: the drive stays off until the firmware restarts), reported as WheelHealth::fault_bits
//   (supervisor: driver_fault, motors off in the same cycle) with fault_code: EMCY with a non-zero error code
//   after the start-up; heartbeat lost (3.5 drive heartbeat periods); a boot-up, or a non-operational
//   heartbeat received after the drive answered the NMT start; Quick stop active or Fault in any TPDO1 of the
//   cycle; the statusword leaving Operation enabled while 0x0F was sent for the whole latency window
//   (status_latency_cycles) and Operation enabled was confirmed; Operation enabled still reported after 0x07
//   for longer than the window + transition_time_s (kStatusMismatch); more TPDO1 frames than SYNCs
//   (kExtraTpdo); every start-up failure above. Not latched: torque actual 0x6077 matching none of the
//   target torques sent (kTorqueMismatchTpdos TPDO1 in a row: WheelHealth::applied_mismatch, FaultReason 13).
// Shut-down (every way out): RPDO1 0x07 + torque 0 to both drives, a SYNC (so synchronous drives act on it),
//   NMT stop (0x02) to both.
// SYNC: producer_sync(k), the CiA 301 SYNC whose counter (1..sync_counter_overflow) steps by one per SYNC;
//   in lockstep 1 + (k mod 240), which a lockstep emulator that knows its step unwraps exactly.
// Lockstep answer (answer_bits/answer_mask): TPDO1 of every drive the master has started (NMT start sent in
//   an earlier cycle); while a drive is not started, the localisation's PoseHeading with counter k mod 256
//   (the emulator sends it after every SDO answer and before the TPDOs of step k).
//
// Robot code: no heap, no exceptions, time = cycle index k, every number a value.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware/drivers/cia402_emcy.hpp"
#include "firmware/drivers/cia402_heartbeat.hpp"
#include "firmware/drivers/cia402_nmt_master.hpp"
#include "firmware/drivers/cia402_sdo_client.hpp"
#include "firmware/drivers/driver_profile.hpp"
#include "hal/protocol/canopen.hpp"

namespace wmr::drivers {

struct Cia402Params {
  // Right, left (1..127, different). Node ids 1-4 are refused: their predefined connection set (CiA 301
  // 7.3.5) holds the project's own frames (PoseHeading 0x301 = RPDO2 of node 1, telemetry 0x381/0x382 = TPDO3
  // of nodes 1/2, heartbeats 0x703/0x704 = nodes 3/4), see check_id_plan().
  std::array<std::uint8_t, kWheels> node_id{5, 6};
  std::uint8_t master_node_id = 4;  // the firmware's own heartbeat 0x704 (the drives consume it)
  double period_s = 0.02;           // loop period: timeouts in cycles derive from it
  // The firmware's heartbeat period: with the cia402 profile the loop sends it every
  // kCia402MasterHeartbeatEveryCycles cycles. It must be at most 1 / kCia402ConsumerPeriods of the drives'
  // consumer time 0x1016 (check()), which heartbeat_times() derives from period_s.
  double master_heartbeat_period_s = 0.02;
  double torque_per_volt_Nm_per_V = 1.92;    // wheel torque per volt of u_a (Table II: ka1; the paper robot)
  double gear_ratio = 48.0;                  // wheel torque / motor torque (Table II: n; the paper robot)
  std::uint16_t max_torque_permille = 2000;  // 0x6072 written at start-up
  std::uint8_t sync_counter_overflow = hal::canopen::kSyncCounterOverflow;  // 0x1019 written (and read back)
  std::int16_t abort_connection_option = 1;                                 // 0x6007: 1 = fault on heartbeat loss
  // A synchronous TPDO may answer a controlword up to this many SYNCs late (a loaded drive, host or bus):
  // the statusword is judged against every controlword of that window (CiA 402 gives a state transition
  // time, not a fixed cycle).
  std::uint32_t status_latency_cycles = 2;
  // Disable operation (0x07) -> Switched on: the time a drive may take (0x605C "disable operation option"
  // may ramp down first) before a statusword still saying Operation enabled is a mismatch.
  double transition_time_s = 0.1;
  double boot_timeout_s = 2.0;
  double sdo_timeout_s = 0.5;
  double pdo_timeout_s = 0.5;   // NMT start -> first TPDO1
  double walk_timeout_s = 1.0;  // first TPDO1 -> Operation enabled
};

// The CANopen times written to the drives at this rate (cia402_heartbeat_times(p.period_s)).
[[nodiscard]] Cia402HeartbeatTimes heartbeat_times(const Cia402Params& p);

// The id plan: the frames this project puts on a cia402 bus besides the drives' own (hal/protocol/wmr.dbc:
// EStop 0x001, EStopReset 0x002, PoseXY 0x300, PoseHeading 0x301, telemetry 0x380-0x382, heartbeats of the
// localisation 0x703 and of the firmware 0x704). nullptr, or a message naming the first collision of one with
// a drive's predefined connection set; `id` gets the colliding COB-id.
[[nodiscard]] const char* check_id_plan(const Cia402Params& p, std::uint32_t& id, std::uint8_t& node);

enum class Cia402FaultKind : std::uint8_t {
  kNone = 0,
  kNeverBooted,        // no boot-up / heartbeat within boot_timeout_s
  kSdoAbort,           // the drive aborted an SDO (index, subindex, abort code)
  kSdoTimeout,         // no SDO response within sdo_timeout_s (code 0x05040000)
  kWrongDevice,        // 0x1000 is not a CiA 402 device, or 0x6076 is 0
  kNoPdo,              // NMT start sent, no TPDO1 within pdo_timeout_s
  kWalkTimeout,        // Operation enabled not reached within walk_timeout_s
  kFaultResetFailed,   // still in Fault after kMaxFaultResets resets (code: the last EMCY code)
  kEmcy,               // EMCY after the start-up (code: the error code)
  kHeartbeatLost,      // no heartbeat within heartbeat_timeout_s
  kNmtNotOperational,  // heartbeat / boot-up says the drive left NMT operational
  kLeftOperation,      // statusword left Operation enabled while enabled (code: statusword)
  kQuickStop,          // statusword: Quick stop active (code: statusword)
  kSyncConfig,         // 0x1019 read back differs from what was written (code: the value read)
  kExtraTpdo,          // more TPDO1 frames than SYNCs: a second sender on the drive's TPDO1 id (code: count)
  kStatusMismatch,     // statusword not reachable from any controlword of the latency window (code: statusword)
};

[[nodiscard]] constexpr const char* to_string(Cia402FaultKind k) {
  switch (k) {
    case Cia402FaultKind::kNone:
      return "none";
    case Cia402FaultKind::kNeverBooted:
      return "drive never booted";
    case Cia402FaultKind::kSdoAbort:
      return "SDO aborted by the drive";
    case Cia402FaultKind::kSdoTimeout:
      return "SDO timeout";
    case Cia402FaultKind::kWrongDevice:
      return "not a CiA 402 drive (0x1000) or rated torque 0x6076 = 0";
    case Cia402FaultKind::kNoPdo:
      return "no TPDO1 after NMT start";
    case Cia402FaultKind::kWalkTimeout:
      return "Operation enabled not reached";
    case Cia402FaultKind::kFaultResetFailed:
      return "drive stays in Fault after fault reset";
    case Cia402FaultKind::kEmcy:
      return "EMCY";
    case Cia402FaultKind::kHeartbeatLost:
      return "heartbeat lost";
    case Cia402FaultKind::kNmtNotOperational:
      return "drive left NMT operational";
    case Cia402FaultKind::kLeftOperation:
      return "statusword left Operation enabled";
    case Cia402FaultKind::kQuickStop:
      return "quick stop active";
    case Cia402FaultKind::kSyncConfig:
      return "0x1019 (SYNC counter overflow) not taken by the drive";
    case Cia402FaultKind::kExtraTpdo:
      return "more TPDO1 than SYNCs (a second sender on the TPDO1 id)";
    case Cia402FaultKind::kStatusMismatch:
      return "statusword does not follow the controlword";
  }
  return "unknown";
}

struct Cia402Fault {
  Cia402FaultKind kind = Cia402FaultKind::kNone;
  std::uint16_t index = 0;  // SDO faults: the object
  std::uint8_t sub = 0;
  std::uint32_t code = 0;  // SDO abort code, EMCY error code or statusword (see Cia402FaultKind)
  std::uint64_t k = 0;     // cycle it was detected in
};

enum class Cia402Phase : std::uint8_t { kReset, kWaitBoot, kSdo, kWaitPdo, kWalk, kReady, kFailed };

[[nodiscard]] constexpr const char* to_string(Cia402Phase p) {
  switch (p) {
    case Cia402Phase::kReset:
      return "reset";
    case Cia402Phase::kWaitBoot:
      return "wait_boot";
    case Cia402Phase::kSdo:
      return "sdo";
    case Cia402Phase::kWaitPdo:
      return "wait_pdo";
    case Cia402Phase::kWalk:
      return "walk";
    case Cia402Phase::kReady:
      return "ready";
    case Cia402Phase::kFailed:
      return "failed";
  }
  return "unknown";
}

inline constexpr std::uint32_t kMaxFaultResets = 3;
inline constexpr std::uint32_t kMaxStatusLatencyCycles = 6;  // Cia402Params::status_latency_cycles at most
inline constexpr std::size_t kCwHistory = kMaxStatusLatencyCycles + 2;
// Torque actual 0x6077 (TPDO1) against the target torques sent (a third node's RPDO1, a drive that does not
// take our commands): a TPDO1 is accepted when its torque actual lies within [min, max] of the targets sent
// in the last status_latency_cycles + 2 cycles (a late TPDO answers an older target, and a drive's torque
// loop lags: a value between an old and a new target), each clamped to +-max_torque_permille (the drive
// saturates at 0x6072), widened by kTorqueTolerancePermille + kTorqueToleranceRelative * the largest |target|
// (the drive measures its torque from its current); a TPDO1 whose statusword is not Operation enabled with a
// torque within kTorqueTolerancePermille of 0 is accepted too (no torque is the safe side). Any other in
// kTorqueMismatchTpdos consecutive TPDO1 of a drive -> applied_mismatch (FaultReason 13).
inline constexpr double kTorqueTolerancePermille = 50.0;  // 5 % of the rated torque 0x6076
inline constexpr double kTorqueToleranceRelative = 0.1;
inline constexpr std::uint32_t kTorqueMismatchTpdos = 3;
inline constexpr std::uint32_t kMaxTpdoPerCycle = 4;  // TPDO1 statuswords judged per cycle
// Supervisor fault bits the profile reports (hal/protocol MotorStatus fault bit meanings; EMCY codes:
// fault_bits_of_emcy, cia402_emcy.hpp).
inline constexpr std::uint8_t kCia402FaultBitStartup = 1U << 4U;  // "internal": start-up failed

class Cia402Profile {
 public:
  using Params = Cia402Params;
  explicit Cia402Profile(const Cia402Params& params);

  bool take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode);
  std::size_t emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out);
  [[nodiscard]] WheelHealth health(std::size_t wheel, std::uint64_t k) const;
  [[nodiscard]] bool ready() const;
  [[nodiscard]] unsigned answer_bits(const hal::CanFrame& f, std::uint64_t k) const;
  [[nodiscard]] unsigned answer_mask() const;
  std::size_t shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const;
  [[nodiscard]] std::uint32_t status_stale_cycles(std::uint32_t fallback) const { return fallback; }
  [[nodiscard]] const DriverCounters& counters() const { return counters_; }
  [[nodiscard]] const Cia402Params& params() const { return params_; }

  // CiA 402 specifics (logs, tests, wmr-firmware's summary).
  // The lockstep SYNC of cycle k: counter 1 + (k mod 240) (one SYNC per cycle).
  [[nodiscard]] static hal::CanFrame sync_frame(std::uint64_t k);
  // The SYNC the producer sends for cycle k: the counter steps by one per SYNC (CiA 301 7.2.5.2.1), also
  // when real-time cycles were skipped; the same k again (a repeated SYNC of one cycle) gives the same frame.
  // In lockstep (k = 0, 1, 2, ...) it equals sync_frame(k).
  [[nodiscard]] hal::CanFrame producer_sync(std::uint64_t k) const;
  [[nodiscard]] Cia402Phase phase(std::size_t wheel) const { return drives_[wheel].phase; }
  [[nodiscard]] const Cia402Fault& fault(std::size_t wheel) const { return drives_[wheel].fault; }
  [[nodiscard]] hal::canopen::DriveState drive_state(std::size_t wheel) const;
  [[nodiscard]] std::uint16_t statusword(std::size_t wheel) const { return drives_[wheel].statusword; }
  [[nodiscard]] std::uint32_t rated_torque_mNm(std::uint32_t wheel) const { return drives_[wheel].rated_torque_mNm; }
  // The target torque (per mille of rated) for u_V on a drive with rated torque rated_mNm.
  [[nodiscard]] std::int16_t torque_permille(double u_V, std::uint32_t rated_mNm) const;
  // Params checks (node ids 1..127, different, not 3 or 4; positive scalings): nullptr or what is wrong.
  [[nodiscard]] static const char* check(const Cia402Params& p);
  // 11-bit frames by the CiA 301 predefined connection set (node n = 1..127): NMT 0x000, SDO request
  // 0x600 + n and LSS 0x7E5 are reconfigurations; RPDO1-4 0x200/0x300/0x400/0x500 + n and SYNC 0x080 (it
  // makes synchronous RPDOs act) are commands; TPDO1-4, SDO response 0x580 + n, EMCY 0x080 + n are feedback.
  // Heartbeat 0x700 + n: with the configured ids a drive's is feedback, the master's (master_node_id, which
  // the drives consume: a forged one keeps a dead master's drive enabled) a reconfiguration; any other
  // node's is unrelated. classify_any: every heartbeat is a reconfiguration (any node may be a master).
  // RTR frames are classified as the id says (an RTR may request a PDO).
  [[nodiscard]] FrameClass classify(const hal::CanFrame& f) const;
  [[nodiscard]] static FrameClass classify_any(const hal::CanFrame& f);

 private:
  struct Drive {
    Cia402Phase phase = Cia402Phase::kReset;
    std::uint64_t deadline_k = 0;
    std::size_t step = 0;
    bool sdo_outstanding = false;
    bool sdo_answered = false;  // this cycle: the outstanding request was answered (take)
    bool booted = false;        // boot-up / heartbeat seen while waiting
    Cia402Fault fault{};
    bool pending_fault = false;  // take() found a fault; emit(k) latches it with k
    Cia402Fault pending{};
    std::uint32_t rated_torque_mNm = 0;
    bool tpdo_seen = false;
    bool tpdo_new = false;  // a TPDO1 arrived this cycle
    std::int64_t tpdo_k = 0;
    std::uint16_t statusword = 0;
    std::int16_t torque_actual = 0;
    std::int32_t position = 0;
    Cia402HeartbeatConsumer heartbeat{};
    Cia402NmtSlaveView nmt{};
    std::uint16_t last_emcy = 0;
    std::uint16_t last_cw = 0;
    bool oe_confirmed = false;  // a TPDO answering 0x0F only showed Operation enabled in this 0x0F run
    std::array<std::uint16_t, kCwHistory> cw_hist{};  // controlwords sent, newest first
    std::uint32_t cw_count = 0;
    std::uint64_t disable_run = 0;                           // consecutive cycles 0x07 was sent
    std::array<std::uint16_t, kMaxTpdoPerCycle> cycle_sw{};  // statuswords of this cycle's TPDO1 frames
    std::array<std::int16_t, kCwHistory> tq_hist{};          // target torques sent with cw_hist, newest first
    std::uint32_t torque_mismatch_run = 0;                   // consecutive TPDO1 whose torque matched no target
    std::uint32_t cycle_sw_count = 0;
    std::uint64_t tpdos_since_ready = 0;  // TPDO1 frames since ready (against the SYNCs sent)
    std::uint64_t syncs_since_ready = 0;
    std::uint32_t fault_resets = 0;
    std::uint64_t ready_k = 0;
    Cia402Configuration steps{};
  };

  [[nodiscard]] Cia402ConfigValues config_values() const;
  [[nodiscard]] Cia402Fault supervise(const Drive& d, std::uint64_t k, bool tpdo_new) const;
  void fail(Drive& d, Cia402FaultKind kind, std::uint64_t k, std::uint32_t code = 0, std::uint16_t index = 0,
            std::uint8_t sub = 0);
  void take_sdo(Drive& d, const hal::CanFrame& f);
  std::size_t emit_drive(std::size_t i, std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out,
                         std::size_t n);
  void put(Drive& d, const hal::CanFrame& f, std::span<hal::CanFrame> out, std::size_t& n);
  static void enter_sdo(Drive& d);
  void step_sdo(Drive& d, std::uint8_t node, std::uint64_t k, std::span<hal::CanFrame> out, std::size_t& n);
  bool step_walk(std::size_t i, std::uint64_t k, std::span<hal::CanFrame> out, std::size_t& n);
  void step_ready(std::size_t i, std::uint64_t k, const DriverCommand& cmd, bool tpdo_new, std::span<hal::CanFrame> out,
                  std::size_t& n);
  static void sent_controlword(Drive& d, std::uint16_t cw, std::int16_t torque = 0);
  void check_torque(Drive& d, std::uint16_t statusword, std::int16_t torque_actual);
  [[nodiscard]] bool window_all(const Drive& d, std::uint16_t cw) const;
  [[nodiscard]] hal::CanFrame rpdo(std::size_t i, std::uint16_t cw, std::int16_t torque) const;
  [[nodiscard]] std::uint64_t cycles(double s) const;
  [[nodiscard]] int wheel_of(std::uint32_t id, std::uint32_t base) const;

  Cia402Params params_;
  Cia402HeartbeatTimes hb_{};
  std::array<Drive, kWheels> drives_{};
  // SYNC producer state (producer_sync): the counter of the last SYNC and its cycle.
  mutable std::uint8_t sync_counter_ = 0;
  mutable std::uint64_t sync_k_ = 0;
  mutable bool sync_sent_ = false;
  DriverCounters counters_{};
};

}  // namespace wmr::drivers
