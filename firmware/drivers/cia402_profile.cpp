#include "firmware/drivers/cia402_profile.hpp"

#include <cmath>

namespace wmr::drivers {

namespace co = hal::canopen;
using co::DriveState;

namespace {

constexpr std::uint8_t kTpdoBytes = 8;           // statusword u16 + torque actual i16 + position actual i32
constexpr std::uint8_t kRpdoBytes = 4;           // controlword u16 + target torque i16
constexpr double kPermille = 1000.0;
constexpr double kMilli = 1000.0;
constexpr std::uint8_t kLocalisationNode = 3;    // native ids that stay native (common-config.md)
constexpr std::uint8_t kFirmwareNode = 4;
constexpr std::uint32_t kIdPoseHeading = 0x301;  // hal/protocol/wmr.dbc: PoseCounter in byte 4, DLC 7
constexpr std::uint8_t kPoseHeadingDlc = 7;
constexpr unsigned kPoseCounterByte = 4;
constexpr unsigned kPoseBit = 1U << 2U;          // answer bit of the localisation's PoseHeading(k)
constexpr std::uint8_t kEmcyDlc = 8;

// Supervisor fault bits (hal/protocol/wmr_protocol.hpp kFault*): the EMCY error-code class (CiA 301 Table 21).
constexpr std::uint8_t kBitOvercurrent = 1U << 0U;
constexpr std::uint8_t kBitOvertemperature = 1U << 1U;
constexpr std::uint8_t kBitUndervoltage = 1U << 2U;
constexpr std::uint8_t kBitEncoder = 1U << 3U;
constexpr std::uint8_t kBitInternal = 1U << 4U;

}  // namespace

std::uint8_t fault_bits_of_emcy(std::uint16_t code) {
  switch (code & 0xF000U) {
    case 0x2000U: return kBitOvercurrent;      // current
    case 0x3000U: return kBitUndervoltage;     // voltage
    case 0x4000U: return kBitOvertemperature;  // temperature
    case 0x7000U: return kBitEncoder;          // additional modules (0x73xx sensors)
    default: return kBitInternal;
  }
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
  if (p.max_torque_permille == 0 || p.max_torque_permille > 0x7FFF) return "cia402 max torque must be in [1, 32767] per mille";
  return nullptr;
}

Cia402Profile::Cia402Profile(const Cia402Params& params) : params_(params) {
  for (std::size_t i = 0; i < kWheels; ++i) build_steps(drives_[i], params_.node_id[i]);
}

void Cia402Profile::build_steps(Drive& d, std::uint8_t n) const {
  const std::uint32_t rpdo_id = co::kCobRpdo1Base + n;
  const std::uint32_t tpdo_id = co::kCobTpdo1Base + n;
  const std::uint32_t consumer =
      (static_cast<std::uint32_t>(params_.master_node_id) << 16U) | params_.consumer_heartbeat_ms;
  d.steps = {{
      {true, co::kObjDeviceType, 0, 0, 4},
      {true, co::kObjRatedTorque, 0, 0, 4},
      {false, co::kObjModesOfOperation, 0, static_cast<std::uint8_t>(co::kModeCyclicSyncTorque), 1},
      // RPDO1: disable, clear, map controlword + target torque, count, synchronous, enable (CiA 301 7.5.2.36).
      {false, co::kObjRpdo1Comm, 1, co::kPdoCobIdInvalid | rpdo_id, 4},
      {false, co::kObjRpdo1Map, 0, 0, 1},
      {false, co::kObjRpdo1Map, 1, co::map_entry(co::kObjControlword, 0, 16), 4},
      {false, co::kObjRpdo1Map, 2, co::map_entry(co::kObjTargetTorque, 0, 16), 4},
      {false, co::kObjRpdo1Map, 0, 2, 1},
      {false, co::kObjRpdo1Comm, 2, co::kTransmissionSync1, 1},
      {false, co::kObjRpdo1Comm, 1, rpdo_id, 4},
      // TPDO1: statusword + torque actual + position actual.
      {false, co::kObjTpdo1Comm, 1, co::kPdoCobIdInvalid | tpdo_id, 4},
      {false, co::kObjTpdo1Map, 0, 0, 1},
      {false, co::kObjTpdo1Map, 1, co::map_entry(co::kObjStatusword, 0, 16), 4},
      {false, co::kObjTpdo1Map, 2, co::map_entry(co::kObjTorqueActual, 0, 16), 4},
      {false, co::kObjTpdo1Map, 3, co::map_entry(co::kObjPositionActual, 0, 32), 4},
      {false, co::kObjTpdo1Map, 0, 3, 1},
      {false, co::kObjTpdo1Comm, 2, co::kTransmissionSync1, 1},
      {false, co::kObjTpdo1Comm, 1, tpdo_id, 4},
      {false, co::kObjMaxTorque, 0, params_.max_torque_permille, 2},
      {false, co::kObjProducerHeartbeat, 0, params_.producer_heartbeat_ms, 2},
      {false, co::kObjConsumerHeartbeat, 1, consumer, 4},
      {false, co::kObjAbortConnection, 0, static_cast<std::uint16_t>(params_.abort_connection_option), 2},
  }};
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
  if (d.phase != Cia402Phase::kSdo || !d.sdo_outstanding || f.dlc != 8) {
    ++counters_.frames_rejected;  // unexpected or malformed SDO response
    return;
  }
  const SdoStep& s = d.steps[d.step];
  if (co::sdo_index(f) != s.index || co::sdo_subindex(f) != s.sub) {
    ++counters_.frames_rejected;  // an answer to something else
    return;
  }
  const std::uint8_t cs = f.data[0];
  if (cs == co::kSdoAbort) {
    d.pending_fault = true;
    d.pending = Cia402Fault{Cia402FaultKind::kSdoAbort, s.index, s.sub, co::le32(f, 4), 0};
    return;
  }
  if (!s.upload) {
    if (cs != co::kSdoDownloadResponse) {
      ++counters_.frames_rejected;
      return;
    }
  } else {
    if ((cs & 0xF3U) != 0x43U) {  // expedited upload response with size indicated
      ++counters_.frames_rejected;
      return;
    }
    const std::uint32_t v = co::le32(f, 4);
    if (s.index == co::kObjDeviceType && (v & 0xFFFFU) != co::kDeviceProfile402) {
      d.pending_fault = true;
      d.pending = Cia402Fault{Cia402FaultKind::kWrongDevice, s.index, s.sub, v, 0};
      return;
    }
    if (s.index == co::kObjRatedTorque) {
      if (v == 0) {
        d.pending_fault = true;
        d.pending = Cia402Fault{Cia402FaultKind::kWrongDevice, s.index, s.sub, v, 0};
        return;
      }
      d.rated_torque_mNm = v;
    }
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
    if (f.dlc != kEmcyDlc) {
      ++counters_.frames_rejected;
      return true;
    }
    d.last_emcy = co::le16(f, 0);
    if (d.phase == Cia402Phase::kReady && d.last_emcy != co::kEmcyNoError) {
      d.pending_fault = true;
      d.pending = Cia402Fault{Cia402FaultKind::kEmcy, 0, 0, d.last_emcy, 0};
    }
    return true;
  }
  w = wheel_of(f.id, co::kCobHeartbeatBase);
  if (w >= 0) {
    ++counters_.frames_taken;
    Drive& d = drives_[static_cast<std::size_t>(w)];
    if (f.dlc != 1) {
      ++counters_.frames_rejected;
      return true;
    }
    d.nmt_state = f.data[0];
    d.heartbeat_seen = true;
    d.heartbeat_k = ctx.data_k(f, false, 0);
    if (d.phase == Cia402Phase::kWaitBoot) d.booted = true;
    if (d.phase == Cia402Phase::kWalk || d.phase == Cia402Phase::kReady || d.phase == Cia402Phase::kWaitPdo) {
      if (f.data[0] == static_cast<std::uint8_t>(co::NmtState::kBootUp)) d.bootup_after_start = true;
    }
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
  const DriveState st = co::decode_statusword(d.statusword);
  const std::uint64_t hb_limit = cycles(params_.heartbeat_timeout_s);
  const std::uint32_t hb_age = age_cycles(d.heartbeat_seen, d.heartbeat_k, k);
  const bool hb_lost = d.heartbeat_seen ? hb_age > hb_limit : k - d.ready_k > hb_limit;
  if (d.bootup_after_start ||
      (d.heartbeat_seen && d.nmt_state != static_cast<std::uint8_t>(co::NmtState::kOperational))) {
    f.kind = Cia402FaultKind::kNmtNotOperational;
    f.code = d.nmt_state;
  } else if (hb_lost) {
    f.kind = Cia402FaultKind::kHeartbeatLost;
    f.code = hb_age;
  } else if (tpdo_new && st == DriveState::kQuickStopActive) {
    f.kind = Cia402FaultKind::kQuickStop;
    f.code = d.statusword;
  } else if (tpdo_new && (st == DriveState::kFault || st == DriveState::kFaultReactionActive)) {
    f.kind = Cia402FaultKind::kEmcy;  // fault without (or before) its EMCY
    f.code = d.last_emcy;
  } else if (tpdo_new && d.oe_confirmed && d.last_cw == co::kCwEnableOperation && st != DriveState::kOperationEnabled) {
    f.kind = Cia402FaultKind::kLeftOperation;
    f.code = d.statusword;
  }
  return f;
}

std::size_t Cia402Profile::emit_drive(std::size_t i, std::uint64_t k, const DriverCommand& cmd,
                                      std::span<hal::CanFrame> out, std::size_t n) {
  Drive& d = drives_[i];
  const std::uint8_t node = params_.node_id[i];
  auto put = [&](const hal::CanFrame& f) {
    if (n >= out.size()) {
      ++counters_.frames_truncated;
      return;
    }
    out[n++] = f;
    ++counters_.frames_emitted;
    if (d.phase != Cia402Phase::kReady) ++counters_.startup_steps;
  };
  if (d.pending_fault) {
    d.pending_fault = false;
    fail(d, d.pending.kind, k, d.pending.code, d.pending.index, d.pending.sub);
  }
  const bool tpdo_new = d.tpdo_new;
  d.tpdo_new = false;
  const DriveState st = co::decode_statusword(d.statusword);

  switch (d.phase) {
    case Cia402Phase::kReset:
      put(co::nmt(co::NmtCommand::kResetCommunication, node));
      d.phase = Cia402Phase::kWaitBoot;
      d.deadline_k = k + cycles(params_.boot_timeout_s);
      break;
    case Cia402Phase::kWaitBoot:
      if (d.booted) {
        d.phase = Cia402Phase::kSdo;
        d.step = 0;
        d.sdo_outstanding = false;
        d.sdo_answered = false;
      } else if (k >= d.deadline_k) {
        fail(d, Cia402FaultKind::kNeverBooted, k);
        break;
      } else {
        break;
      }
      [[fallthrough]];
    case Cia402Phase::kSdo:
      if (d.sdo_outstanding && d.sdo_answered) {
        d.sdo_outstanding = false;
        d.sdo_answered = false;
        ++d.step;
      } else if (d.sdo_outstanding && k >= d.deadline_k) {
        fail(d, Cia402FaultKind::kSdoTimeout, k, co::kAbortTimeout, d.steps[d.step].index, d.steps[d.step].sub);
        break;
      }
      if (d.step >= kCia402SdoSteps) {
        put(co::nmt(co::NmtCommand::kStart, node));
        d.phase = Cia402Phase::kWaitPdo;
        d.deadline_k = k + cycles(params_.pdo_timeout_s);
        d.tpdo_seen = false;
        break;
      }
      if (!d.sdo_outstanding) {
        const SdoStep& s = d.steps[d.step];
        put(s.upload ? co::sdo_upload(node, s.index, s.sub) : co::sdo_download(node, s.index, s.sub, s.value, s.size));
        d.sdo_outstanding = true;
        d.deadline_k = k + cycles(params_.sdo_timeout_s);
      }
      break;
    case Cia402Phase::kNmtStart:
      break;
    case Cia402Phase::kWaitPdo:
      if (!d.tpdo_seen) {
        if (k >= d.deadline_k) fail(d, Cia402FaultKind::kNoPdo, k);
        break;
      }
      d.phase = Cia402Phase::kWalk;
      d.deadline_k = k + cycles(params_.walk_timeout_s);
      [[fallthrough]];
    case Cia402Phase::kWalk: {
      if (d.bootup_after_start) {
        fail(d, Cia402FaultKind::kNmtNotOperational, k, 0);
        break;
      }
      if (st == DriveState::kOperationEnabled && d.last_cw == co::kCwEnableOperation) {
        d.phase = Cia402Phase::kReady;
        d.ready_k = k;
        d.oe_confirmed = true;
        // fall through to the cyclic command below in this very cycle
      } else if (k >= d.deadline_k) {
        fail(d, Cia402FaultKind::kWalkTimeout, k, d.statusword);
        break;
      } else {
        std::uint16_t cw = co::kCwShutdown;
        switch (st) {
          case DriveState::kFault:
          case DriveState::kFaultReactionActive:
            if ((d.last_cw & co::kCwFaultReset) != 0) {
              cw = co::kCwDisableVoltage;  // bit 7 low again, so the next reset is a rising edge
            } else if (d.fault_resets >= kMaxFaultResets) {
              fail(d, Cia402FaultKind::kFaultResetFailed, k, d.last_emcy);
              return n;
            } else {
              cw = co::kCwFaultReset;
              ++d.fault_resets;
            }
            break;
          case DriveState::kSwitchOnDisabled: cw = co::kCwShutdown; break;
          case DriveState::kReadyToSwitchOn: cw = co::kCwSwitchOn; break;
          case DriveState::kSwitchedOn: cw = co::kCwEnableOperation; break;
          case DriveState::kOperationEnabled: cw = co::kCwEnableOperation; break;
          case DriveState::kQuickStopActive: cw = co::kCwDisableVoltage; break;
          default: cw = co::kCwShutdown; break;
        }
        (void)tpdo_new;
        d.last_cw = cw;
        put(rpdo(i, cw, 0));
        break;
      }
      [[fallthrough]];
    }
    case Cia402Phase::kReady: {
      if (d.fault.kind == Cia402FaultKind::kNone) {
        const Cia402Fault f = supervise(d, k, tpdo_new);
        if (f.kind != Cia402FaultKind::kNone) fail(d, f.kind, k, f.code);
      }
      if (tpdo_new && st == DriveState::kOperationEnabled && d.last_cw == co::kCwEnableOperation) d.oe_confirmed = true;
      const bool drive = cmd.enable && d.fault.kind == Cia402FaultKind::kNone;
      const std::uint16_t cw = drive ? co::kCwEnableOperation : co::kCwSwitchOn;
      if (cw != co::kCwEnableOperation) d.oe_confirmed = false;
      d.last_cw = cw;
      put(rpdo(i, cw, drive ? torque_permille(cmd.u_V[i], d.rated_torque_mNm) : std::int16_t{0}));
      break;
    }
    case Cia402Phase::kFailed:
      break;
  }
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
  h.heartbeat_age_cycles = d.phase == Cia402Phase::kReady ? age_cycles(d.heartbeat_seen, d.heartbeat_k, k)
                                                          : h.status_age_cycles;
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
  if (d.rated_torque_mNm > 0 && d.tpdo_seen) {
    // Torque actual (per mille of rated, motor side) as the voltage equivalent of u_a.
    const double motor_Nm = static_cast<double>(d.torque_actual) / kPermille * static_cast<double>(d.rated_torque_mNm) / kMilli;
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
  for (std::size_t i = 0; i < kWheels; ++i) put(co::nmt(co::NmtCommand::kStop, params_.node_id[i]));
  return n;
}

}  // namespace wmr::drivers
