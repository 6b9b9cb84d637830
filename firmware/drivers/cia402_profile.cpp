#include "firmware/drivers/cia402_profile.hpp"

#include <cmath>
#include <cstdio>

#include "firmware/drivers/cia402_sdo_client.hpp"
#include "firmware/drivers/cia402_walk.hpp"

namespace wmr::drivers {

namespace co = hal::canopen;
using co::DriveState;

namespace {

constexpr std::uint8_t kTpdoBytes = 8;  // statusword u16 + torque actual i16 + position actual i32
constexpr std::uint8_t kRpdoBytes = 4;  // controlword u16 + target torque i16
constexpr double kPermille = 1000.0;
constexpr double kMilli = 1000.0;
constexpr std::uint8_t kLocalisationNode = 3;  // native ids that stay native (common-config.md)
constexpr std::uint8_t kFirmwareNode = 4;
constexpr std::uint32_t kIdPoseHeading = 0x301;  // hal/protocol/wmr.dbc: PoseCounter in byte 4, DLC 7
constexpr std::uint8_t kPoseHeadingDlc = 7;
constexpr unsigned kPoseCounterByte = 4;
constexpr unsigned kPoseBit = 1U << 2U;  // answer bit of the localisation's PoseHeading(k)
// The project's own frames on a cia402 bus (hal/protocol/wmr.dbc), checked against the drives' predefined
// connection set.
struct OwnFrame {
  std::uint32_t id;
  const char* name;
};
constexpr OwnFrame kOwnFrames[] = {
    {0x001, "EStop"},
    {0x002, "EStopReset"},
    {0x300, "PoseXY"},
    {0x301, "PoseHeading"},
    {0x380, "ControllerStatus"},
    {0x381, "ControllerErrors"},
    {0x382, "ConfigFingerprint"},
    {0x703, "HeartbeatLocalisation"},
    {0x704, "HeartbeatFirmware"},
};
constexpr std::size_t kIdPlanMessage = 160;
char g_id_plan_message[kIdPlanMessage];  // check_id_plan's message (start-up only, one thread)

}  // namespace

Cia402HeartbeatTimes heartbeat_times(const Cia402Params& p) { return cia402_heartbeat_times(p.period_s); }

const char* check_id_plan(const Cia402Params& p, std::uint32_t& id, std::uint8_t& node) {
  for (const std::uint8_t n : p.node_id) {
    for (const std::uint32_t cob : co::predefined_ids(n)) {
      for (const OwnFrame& own : kOwnFrames) {
        if (own.id != cob) continue;
        id = cob;
        node = n;
        std::snprintf(g_id_plan_message, sizeof g_id_plan_message,
                      "cia402 node %u collides with the project's frames: %s 0x%03X is in node %u's predefined "
                      "connection set (CiA 301); use node ids 5..127",
                      static_cast<unsigned>(n), own.name, static_cast<unsigned>(own.id), static_cast<unsigned>(n));
        return g_id_plan_message;
      }
    }
  }
  return nullptr;
}

const char* Cia402Profile::check(const Cia402Params& p) {
  for (const std::uint8_t n : p.node_id) {
    if (n < co::kMinNodeId || n > co::kMaxNodeId) return "cia402 node ids must be in [1, 127]";
    if (n == kLocalisationNode || n == kFirmwareNode || n == p.master_node_id) {
      return "cia402 node ids must not be 3 (localisation) or 4 (firmware heartbeat)";
    }
  }
  if (p.node_id[0] == p.node_id[1]) return "cia402 node ids of the two drives must differ";
  if (!(p.period_s > 0.0) || !(p.torque_per_volt_Nm_per_V > 0.0) || !(p.gear_ratio > 0.0)) {
    return "cia402 period, torque per volt and gear ratio must be positive";
  }
  if (p.max_torque_permille == 0 || p.max_torque_permille > 0x7FFF)
    return "cia402 max torque must be in [1, 32767] per mille";
  if (p.sync_counter_overflow < co::kSyncCounterOverflowMin || p.sync_counter_overflow > co::kSyncCounterOverflow) {
    return "cia402 SYNC counter overflow (0x1019) must be in [2, 240]";
  }
  if (!(p.master_heartbeat_period_s > 0.0)) return "cia402 firmware heartbeat period must be positive";
  if (!cia402_master_heartbeat_fits(p.master_heartbeat_period_s, heartbeat_times(p))) {
    return "cia402 firmware heartbeat period must be at most a third of the drives' consumer time (0x1016)";
  }
  if (p.status_latency_cycles > kMaxStatusLatencyCycles) return "cia402 status latency must be at most 6 cycles";
  std::uint32_t id = 0;
  std::uint8_t node = 0;
  return check_id_plan(p, id, node);
}

Cia402Profile::Cia402Profile(const Cia402Params& params) : params_(params), hb_(heartbeat_times(params)) {
  for (std::size_t i = 0; i < kWheels; ++i)
    drives_[i].steps = cia402_configuration(config_values(), params_.node_id[i]);
}

Cia402ConfigValues Cia402Profile::config_values() const {
  Cia402ConfigValues v;
  v.sync_counter_overflow = params_.sync_counter_overflow;
  v.master_node_id = params_.master_node_id;
  v.consumer_heartbeat_ms = hb_.consumer_ms;
  v.producer_heartbeat_ms = hb_.producer_ms;
  v.max_torque_permille = params_.max_torque_permille;
  v.abort_connection_option = params_.abort_connection_option;
  return v;
}

std::uint64_t Cia402Profile::cycles(double s) const {
  const double c = std::ceil(s / params_.period_s - 1e-9);
  return c < 1.0 ? 1U : static_cast<std::uint64_t>(c);
}

int Cia402Profile::wheel_of(std::uint32_t id, std::uint32_t base) const {
  for (std::size_t i = 0; i < kWheels; ++i) {
    if (id == base + params_.node_id[i]) return static_cast<int>(i);
  }
  return -1;
}

hal::CanFrame Cia402Profile::sync_frame(std::uint64_t k) {
  hal::CanFrame f = co::std_frame(co::kCobSync, 1);
  f.data[0] = co::sync_counter(k);
  return f;
}

hal::CanFrame Cia402Profile::producer_sync(std::uint64_t k) const {
  if (!sync_sent_) {
    sync_counter_ = co::sync_counter(k);  // the first SYNC: as in lockstep (k = 0 gives 1)
    sync_sent_ = true;
  } else if (k != sync_k_) {
    sync_counter_ = sync_counter_ >= params_.sync_counter_overflow ? std::uint8_t{1}
                                                                   : static_cast<std::uint8_t>(sync_counter_ + 1U);
  }
  sync_k_ = k;
  hal::CanFrame f = co::std_frame(co::kCobSync, 1);
  f.data[0] = sync_counter_;
  return f;
}

DriveState Cia402Profile::drive_state(std::size_t wheel) const {
  return drives_[wheel].tpdo_seen ? co::decode_statusword(drives_[wheel].statusword) : DriveState::kUnknown;
}

std::int16_t Cia402Profile::torque_permille(double u_V, std::uint32_t rated_mNm) const {
  if (rated_mNm == 0 || !std::isfinite(u_V)) return 0;
  // tau_motor = ka1_equiv u / n (N m), in per mille of the rated torque (mN m).
  const double motor_Nm = params_.torque_per_volt_Nm_per_V * u_V / params_.gear_ratio;
  double pm = std::round(motor_Nm * kMilli * kPermille / static_cast<double>(rated_mNm));
  const auto max = static_cast<double>(params_.max_torque_permille);
  if (pm > max) pm = max;
  if (pm < -max) pm = -max;
  return static_cast<std::int16_t>(pm);
}

void Cia402Profile::fail(Drive& d, Cia402FaultKind kind, std::uint64_t k, std::uint32_t code, std::uint16_t index,
                         std::uint8_t sub) {
  if (d.fault.kind != Cia402FaultKind::kNone) return;  // the first fault is kept
  d.fault = Cia402Fault{kind, index, sub, code, k};
  if (d.phase != Cia402Phase::kReady) d.phase = Cia402Phase::kFailed;
  ++counters_.faults;
}

void Cia402Profile::take_sdo(Drive& d, const hal::CanFrame& f) {
  if (d.phase != Cia402Phase::kSdo || !d.sdo_outstanding) {
    ++counters_.frames_rejected;  // unexpected SDO response
    return;
  }
  const Cia402SdoStep& s = d.steps[d.step];
  const Cia402SdoResponse r = cia402_sdo_response(s, f);
  auto pending = [&](Cia402FaultKind kind, std::uint32_t code) {
    d.pending_fault = true;
    d.pending = Cia402Fault{kind, s.index, s.sub, code, 0};
  };
  switch (r.outcome) {
    case Cia402SdoOutcome::kRejected:
      ++counters_.frames_rejected;
      return;
    case Cia402SdoOutcome::kAborted:
      pending(Cia402FaultKind::kSdoAbort, r.value);
      return;
    case Cia402SdoOutcome::kMismatch:
      pending(Cia402FaultKind::kSyncConfig, r.value);
      return;
    case Cia402SdoOutcome::kDone:
      break;
  }
  // What the uploaded values mean to the profile.
  if (s.upload && s.index == co::kObjDeviceType && (r.value & 0xFFFFU) != co::kDeviceProfile402) {
    pending(Cia402FaultKind::kWrongDevice, r.value);
    return;
  }
  if (s.upload && s.index == co::kObjRatedTorque) {
    if (r.value == 0) {
      pending(Cia402FaultKind::kWrongDevice, r.value);
      return;
    }
    d.rated_torque_mNm = r.value;
  }
  d.sdo_answered = true;
}

bool Cia402Profile::take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& /*decode*/) {
  if (f.extended || f.rtr || f.error) return false;
  int w = wheel_of(f.id, co::kCobTpdo1Base);
  if (w >= 0) {
    ++counters_.frames_taken;
    Drive& d = drives_[static_cast<std::size_t>(w)];
    if (f.dlc != kTpdoBytes) {
      ++counters_.frames_rejected;
      return true;
    }
    d.statusword = co::le16(f, 0);
    d.torque_actual = static_cast<std::int16_t>(co::le16(f, 2));
    d.position = static_cast<std::int32_t>(co::le32(f, 4));
    d.tpdo_seen = true;
    d.tpdo_new = true;
    // Every TPDO1 of the cycle is judged, not only the last: a spoofed "Operation enabled" after the drive's
    // own "Quick stop active" does not hide it.
    if (d.cycle_sw_count < kMaxTpdoPerCycle) d.cycle_sw[d.cycle_sw_count++] = d.statusword;
    if (d.phase == Cia402Phase::kReady) {
      ++d.tpdos_since_ready;
      check_torque(d, d.statusword, d.torque_actual);
    }
    d.tpdo_k = ctx.data_k(f, false, 0);
    return true;
  }
  w = wheel_of(f.id, co::kCobSdoTxBase);
  if (w >= 0) {
    ++counters_.frames_taken;
    take_sdo(drives_[static_cast<std::size_t>(w)], f);
    return true;
  }
  w = wheel_of(f.id, co::kCobEmcyBase);
  if (w >= 0) {
    ++counters_.frames_taken;
    Drive& d = drives_[static_cast<std::size_t>(w)];
    const Cia402Emcy e = cia402_emcy_decode(f);
    if (!e.valid) {
      ++counters_.frames_rejected;
      return true;
    }
    d.last_emcy = e.code;
    if (d.phase == Cia402Phase::kReady && e.is_error()) {
      d.pending_fault = true;
      d.pending = Cia402Fault{Cia402FaultKind::kEmcy, 0, 0, d.last_emcy, 0};
    }
    return true;
  }
  w = wheel_of(f.id, co::kCobHeartbeatBase);
  if (w >= 0) {
    ++counters_.frames_taken;
    Drive& d = drives_[static_cast<std::size_t>(w)];
    std::uint8_t state = 0;
    if (!cia402_heartbeat_decode(f, state)) {
      ++counters_.frames_rejected;
      return true;
    }
    d.heartbeat.on_heartbeat(ctx.data_k(f, false, 0));
    if (d.phase == Cia402Phase::kWaitBoot) d.booted = true;
    // The NMT state a heartbeat reports is judged only once the drive answered the NMT start with a TPDO.
    d.nmt.on_heartbeat(state, d.phase == Cia402Phase::kWalk || d.phase == Cia402Phase::kReady);
    return true;
  }
  return false;
}

hal::CanFrame Cia402Profile::rpdo(std::size_t i, std::uint16_t cw, std::int16_t torque) const {
  hal::CanFrame f = co::std_frame(co::kCobRpdo1Base + params_.node_id[i], kRpdoBytes);
  co::put_le16(f, 0, cw);
  co::put_le16(f, 2, static_cast<std::uint16_t>(torque));
  return f;
}

bool Cia402Profile::window_all(const Drive& d, std::uint16_t cw) const {
  // The controlwords a TPDO of this cycle may answer: those sent in the last status_latency_cycles + 1 cycles.
  const std::uint32_t n = params_.status_latency_cycles + 1U;
  if (d.cw_count < n) return false;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (d.cw_hist[i] != cw) return false;
  }
  return true;
}

Cia402Fault Cia402Profile::supervise(const Drive& d, std::uint64_t k, bool tpdo_new) const {
  // Supervision of a running drive (kReady). Pure: health() shows the fault in the very cycle its cause
  // arrived, emit() latches it.
  Cia402Fault f{};
  f.k = k;
  if (d.pending_fault) {
    f = d.pending;
    f.k = k;
    return f;
  }
  if (d.phase != Cia402Phase::kReady) return Cia402Fault{};
  const std::uint64_t hb_limit = cycles(hb_.master_timeout_s);
  const std::uint32_t hb_age = age_cycles(d.heartbeat.seen(), d.heartbeat.k(), k);
  if (d.nmt.left_operational()) {
    f.kind = Cia402FaultKind::kNmtNotOperational;
    f.code = d.nmt.state();
    return f;
  }
  if (d.heartbeat.lost(k, d.ready_k, hb_limit)) {
    f.kind = Cia402FaultKind::kHeartbeatLost;
    f.code = hb_age;
    return f;
  }
  if (d.tpdos_since_ready > d.syncs_since_ready + params_.status_latency_cycles + 1U) {
    f.kind = Cia402FaultKind::kExtraTpdo;
    f.code = static_cast<std::uint32_t>(d.tpdos_since_ready - d.syncs_since_ready);
    return f;
  }
  if (!tpdo_new) return f;
  const bool enabling = window_all(d, co::kCwEnableOperation);
  const bool disabling = d.disable_run > params_.status_latency_cycles + cycles(params_.transition_time_s);
  for (std::uint32_t i = 0; i < d.cycle_sw_count; ++i) {
    const std::uint16_t sw = d.cycle_sw[i];
    const DriveState st = co::decode_statusword(sw);
    if (st == DriveState::kQuickStopActive) {
      f.kind = Cia402FaultKind::kQuickStop;
      f.code = sw;
      return f;
    }
    if (st == DriveState::kFault || st == DriveState::kFaultReactionActive) {
      f.kind = Cia402FaultKind::kEmcy;  // fault without (or before) its EMCY
      f.code = d.last_emcy;
      return f;
    }
    // 0x0F for the whole latency window, Operation enabled already confirmed in this run: anything else is
    // the drive leaving it (CiA 402 transitions 9, 11, 13 are the drive's own).
    if (enabling && d.oe_confirmed && !cia402_explains(co::kCwEnableOperation, sw)) {
      f.kind = Cia402FaultKind::kLeftOperation;
      f.code = sw;
      return f;
    }
    // 0x07 (disable operation, transition 5) for longer than the latency and the transition time, and the
    // statusword still says Operation enabled: it does not follow the controlword.
    if (disabling && !cia402_explains(co::kCwSwitchOn, sw)) {
      f.kind = Cia402FaultKind::kStatusMismatch;
      f.code = sw;
      return f;
    }
  }
  return f;
}

void Cia402Profile::sent_controlword(Drive& d, std::uint16_t cw, std::int16_t torque) {
  for (std::size_t i = kCwHistory - 1; i > 0; --i) {
    d.cw_hist[i] = d.cw_hist[i - 1];
    d.tq_hist[i] = d.tq_hist[i - 1];
  }
  d.cw_hist[0] = cw;
  d.tq_hist[0] = torque;
  if (d.cw_count < kCwHistory) ++d.cw_count;
  d.last_cw = cw;
  d.disable_run = cw == co::kCwSwitchOn ? d.disable_run + 1U : 0U;
}

void Cia402Profile::put(Drive& d, const hal::CanFrame& f, std::span<hal::CanFrame> out, std::size_t& n) {
  if (n >= out.size()) {
    ++counters_.frames_truncated;
    return;
  }
  out[n++] = f;
  ++counters_.frames_emitted;
  if (d.phase != Cia402Phase::kReady) ++counters_.startup_steps;
}

void Cia402Profile::enter_sdo(Drive& d) {
  d.phase = Cia402Phase::kSdo;
  d.step = 0;
  d.sdo_outstanding = false;
  d.sdo_answered = false;
}

// SDO client: one expedited request outstanding at a time; the next one in the cycle its answer arrived.
void Cia402Profile::step_sdo(Drive& d, std::uint8_t node, std::uint64_t k, std::span<hal::CanFrame> out,
                             std::size_t& n) {
  if (d.sdo_outstanding && d.sdo_answered) {
    d.sdo_outstanding = false;
    d.sdo_answered = false;
    ++d.step;
  } else if (d.sdo_outstanding && k >= d.deadline_k) {
    fail(d, Cia402FaultKind::kSdoTimeout, k, co::kAbortTimeout, d.steps[d.step].index, d.steps[d.step].sub);
    return;
  }
  if (d.step >= kCia402SdoSteps) {
    // NMT start; only heartbeats after the drive answered it count for its NMT state.
    put(d, cia402_nmt_frame(Cia402NmtCommand::kStart, node), out, n);
    d.phase = Cia402Phase::kWaitPdo;
    d.deadline_k = k + cycles(params_.pdo_timeout_s);
    d.tpdo_seen = false;
    d.nmt.start_sent();
    return;
  }
  if (!d.sdo_outstanding) {
    const Cia402SdoStep& s = d.steps[d.step];
    put(d, s.upload ? co::sdo_upload(node, s.index, s.sub) : co::sdo_download(node, s.index, s.sub, s.value, s.size),
        out, n);
    d.sdo_outstanding = true;
    d.deadline_k = k + cycles(params_.sdo_timeout_s);
  }
}

// The controlword walk (cia402_walk.hpp) until Operation enabled with 0x0F sent: then ready.
bool Cia402Profile::step_walk(std::size_t i, std::uint64_t k, std::span<hal::CanFrame> out, std::size_t& n) {
  Drive& d = drives_[i];
  if (d.nmt.booted_after_start()) {
    fail(d, Cia402FaultKind::kNmtNotOperational, k, 0);
    return false;
  }
  const Cia402WalkStep w = cia402_walk(d.statusword, d.last_cw);
  if (w.enabled) {
    d.phase = Cia402Phase::kReady;
    d.ready_k = k;
    return true;
  }
  if (k >= d.deadline_k) {
    fail(d, Cia402FaultKind::kWalkTimeout, k, d.statusword);
    return false;
  }
  if (w.fault_reset) {
    if (d.fault_resets >= kMaxFaultResets) {
      fail(d, Cia402FaultKind::kFaultResetFailed, k, d.last_emcy);
      return false;
    }
    ++d.fault_resets;
  }
  sent_controlword(d, w.controlword);
  put(d, rpdo(i, w.controlword, 0), out, n);
  return false;
}

// Torque actual of a TPDO1 against the targets of the window (see kTorqueTolerancePermille).
void Cia402Profile::check_torque(Drive& d, std::uint16_t statusword, std::int16_t torque_actual) {
  const std::uint32_t n_window = params_.status_latency_cycles + 2U;
  const std::uint32_t n = d.cw_count < n_window ? d.cw_count : n_window;
  if (n == 0) return;
  const auto max = static_cast<double>(params_.max_torque_permille);
  double lo = max;
  double hi = -max;
  double largest = 0.0;
  for (std::uint32_t j = 0; j < n; ++j) {
    double t = static_cast<double>(d.tq_hist[j]);
    t = t > max ? max : (t < -max ? -max : t);
    lo = t < lo ? t : lo;
    hi = t > hi ? t : hi;
    largest = std::fabs(t) > largest ? std::fabs(t) : largest;
  }
  const double tol = kTorqueTolerancePermille + kTorqueToleranceRelative * largest;
  const auto actual = static_cast<double>(torque_actual);
  const bool off = co::decode_statusword(statusword) != DriveState::kOperationEnabled &&
                   std::fabs(actual) <= kTorqueTolerancePermille;
  const bool match = off || (actual >= lo - tol && actual <= hi + tol);
  ++counters_.applied_checks;
  if (match) {
    d.torque_mismatch_run = 0;
  } else {
    ++counters_.applied_mismatches;
    if (d.torque_mismatch_run < kTorqueMismatchTpdos) ++d.torque_mismatch_run;
  }
}

// Cyclic: supervision, then RPDO1 (0x0F + torque when driving, 0x07 + 0 otherwise).
void Cia402Profile::step_ready(std::size_t i, std::uint64_t k, const DriverCommand& cmd, bool tpdo_new,
                               std::span<hal::CanFrame> out, std::size_t& n) {
  Drive& d = drives_[i];
  ++d.syncs_since_ready;
  if (d.fault.kind == Cia402FaultKind::kNone) {
    const Cia402Fault f = supervise(d, k, tpdo_new);
    if (f.kind != Cia402FaultKind::kNone) fail(d, f.kind, k, f.code);
  }
  if (tpdo_new && window_all(d, co::kCwEnableOperation)) {
    bool all_enabled = true;
    for (std::uint32_t j = 0; j < d.cycle_sw_count; ++j) {
      all_enabled = all_enabled && co::decode_statusword(d.cycle_sw[j]) == DriveState::kOperationEnabled;
    }
    if (all_enabled) d.oe_confirmed = true;
  }
  const bool drive = cmd.enable && d.fault.kind == Cia402FaultKind::kNone;
  const std::uint16_t cw = drive ? co::kCwEnableOperation : co::kCwSwitchOn;
  if (cw != co::kCwEnableOperation) d.oe_confirmed = false;
  const std::int16_t torque = drive ? torque_permille(cmd.u_V[i], d.rated_torque_mNm) : std::int16_t{0};
  sent_controlword(d, cw, torque);
  put(d, rpdo(i, cw, torque), out, n);
}

std::size_t Cia402Profile::emit_drive(std::size_t i, std::uint64_t k, const DriverCommand& cmd,
                                      std::span<hal::CanFrame> out, std::size_t n) {
  Drive& d = drives_[i];
  const std::uint8_t node = params_.node_id[i];
  if (d.pending_fault) {
    d.pending_fault = false;
    fail(d, d.pending.kind, k, d.pending.code, d.pending.index, d.pending.sub);
  }
  const bool tpdo_new = d.tpdo_new;
  d.tpdo_new = false;

  switch (d.phase) {
    case Cia402Phase::kReset:  // NMT master: reset communication, the drive answers with its boot-up
      put(d, cia402_nmt_frame(Cia402NmtCommand::kResetCommunication, node), out, n);
      d.phase = Cia402Phase::kWaitBoot;
      d.deadline_k = k + cycles(params_.boot_timeout_s);
      break;
    case Cia402Phase::kWaitBoot:
      if (d.booted) {
        enter_sdo(d);
        step_sdo(d, node, k, out, n);
      } else if (k >= d.deadline_k) {
        fail(d, Cia402FaultKind::kNeverBooted, k);
      }
      break;
    case Cia402Phase::kSdo:
      step_sdo(d, node, k, out, n);
      break;
    case Cia402Phase::kWaitPdo:
      if (!d.tpdo_seen) {
        if (k >= d.deadline_k) fail(d, Cia402FaultKind::kNoPdo, k);
        break;
      }
      d.phase = Cia402Phase::kWalk;
      d.deadline_k = k + cycles(params_.walk_timeout_s);
      if (step_walk(i, k, out, n)) step_ready(i, k, cmd, tpdo_new, out, n);
      break;
    case Cia402Phase::kWalk:
      if (step_walk(i, k, out, n)) step_ready(i, k, cmd, tpdo_new, out, n);
      break;
    case Cia402Phase::kReady:
      step_ready(i, k, cmd, tpdo_new, out, n);
      break;
    case Cia402Phase::kFailed:
      break;
  }
  d.cycle_sw_count = 0;
  return n;
}

std::size_t Cia402Profile::emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < kWheels; ++i) n = emit_drive(i, k, cmd, out, n);
  return n;
}

bool Cia402Profile::ready() const {
  for (const Drive& d : drives_) {
    if (d.phase != Cia402Phase::kReady) return false;
  }
  return true;
}

WheelHealth Cia402Profile::health(std::size_t wheel, std::uint64_t k) const {
  WheelHealth h;
  const Drive& d = drives_[wheel];
  h.status_age_cycles = age_cycles(d.tpdo_seen, d.tpdo_k, k);
  h.heartbeat_age_cycles =
      d.phase == Cia402Phase::kReady ? age_cycles(d.heartbeat.seen(), d.heartbeat.k(), k) : h.status_age_cycles;
  const DriveState st = co::decode_statusword(d.statusword);
  h.enabled = d.tpdo_seen && st == DriveState::kOperationEnabled;
  h.operational = d.phase == Cia402Phase::kReady && d.fault.kind == Cia402FaultKind::kNone &&
                  (st == DriveState::kOperationEnabled || st == DriveState::kSwitchedOn);
  const Cia402Fault f = d.fault.kind != Cia402FaultKind::kNone ? d.fault : supervise(d, k, d.tpdo_new);
  if (f.kind != Cia402FaultKind::kNone) {
    h.fault_bits = f.kind == Cia402FaultKind::kEmcy ? fault_bits_of_emcy(static_cast<std::uint16_t>(f.code))
                                                    : kCia402FaultBitStartup;
    h.fault_code = f.code;
    h.operational = false;
  }
  h.applied_mismatch = d.phase == Cia402Phase::kReady && d.torque_mismatch_run >= kTorqueMismatchTpdos;
  if (d.rated_torque_mNm > 0 && d.tpdo_seen) {
    // Torque actual (per mille of rated, motor side) as the voltage equivalent of u_a.
    const double motor_Nm =
        static_cast<double>(d.torque_actual) / kPermille * static_cast<double>(d.rated_torque_mNm) / kMilli;
    h.applied_V = motor_Nm * params_.gear_ratio / params_.torque_per_volt_Nm_per_V;
  }
  if (d.tpdo_seen) {
    h.position_valid = true;
    h.position_rad = static_cast<double>(d.position);  // motor increments (the drive's 0x6064 units)
  }
  return h;
}

unsigned Cia402Profile::answer_bits(const hal::CanFrame& f, std::uint64_t k) const {
  if (f.extended || f.rtr || f.error) return 0U;
  unsigned bits = 0U;
  if (f.id == kIdPoseHeading && f.dlc == kPoseHeadingDlc &&
      f.data[kPoseCounterByte] == static_cast<std::uint8_t>(k & 0xFFU)) {
    bits = kPoseBit;
  }
  const int w = wheel_of(f.id, co::kCobTpdo1Base);
  if (w >= 0 && f.dlc == kTpdoBytes) bits = 1U << static_cast<unsigned>(w);
  return bits & answer_mask();  // the loop waits for exactly the mask
}

unsigned Cia402Profile::answer_mask() const {
  unsigned m = 0;
  bool all_started = true;
  for (std::size_t i = 0; i < kWheels; ++i) {
    const Drive& d = drives_[i];
    const bool started = d.phase == Cia402Phase::kWaitPdo || d.phase == Cia402Phase::kWalk ||
                         d.phase == Cia402Phase::kReady || (d.phase == Cia402Phase::kFailed && d.tpdo_seen);
    if (started) {
      m |= 1U << static_cast<unsigned>(i);
    } else {
      all_started = false;
    }
  }
  return all_started ? m : m | kPoseBit;
}

std::size_t Cia402Profile::shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const {
  std::size_t n = 0;
  auto put = [&](const hal::CanFrame& f) {
    if (n < out.size()) out[n++] = f;
  };
  // Disable operation, torque 0; a SYNC so that synchronous RPDOs take effect; then NMT stop.
  for (std::size_t i = 0; i < kWheels; ++i) put(rpdo(i, co::kCwSwitchOn, 0));
  put(sync_frame(k));
  for (std::size_t i = 0; i < kWheels; ++i) put(cia402_nmt_frame(Cia402NmtCommand::kStop, params_.node_id[i]));
  return n;
}

}  // namespace wmr::drivers
