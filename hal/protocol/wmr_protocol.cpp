// Encode/decode of the wmr-sofbc wire protocol (see wmr_protocol.hpp and wmr.dbc).
#include "hal/protocol/wmr_protocol.hpp"

#include <cmath>

#include "hal/protocol/e2e.hpp"

namespace wmr::hal::protocol {
namespace {

using Payload = std::array<std::uint8_t, CanFrame::kMaxDlc>;

constexpr std::uint64_t kByteBits = 8U;

std::uint64_t load_le(const Payload& d) {
  std::uint64_t w = 0;
  for (std::size_t i = 0; i < d.size(); ++i) w |= static_cast<std::uint64_t>(d[i]) << (kByteBits * i);
  return w;
}

void store_le(Payload& d, std::uint64_t w) {
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = static_cast<std::uint8_t>(w >> (kByteBits * i));
}

constexpr std::uint64_t mask_of(std::uint8_t length) {
  return length >= 64U ? ~std::uint64_t{0} : ((std::uint64_t{1} << length) - 1U);
}

void begin_frame(const MessageSpec& m, CanFrame& out) {
  out = CanFrame{};
  out.id = m.id;
  out.dlc = m.dlc;
}

// Encode one physical value into out.data; the first failing status wins.
CodecStatus put_physical(CanFrame& out, const SignalSpec& s, double physical, CodecStatus so_far) {
  if (so_far != CodecStatus::kOk) return so_far;
  std::int64_t raw = 0;
  const CodecStatus st = to_raw(s, physical, raw);
  if (st == CodecStatus::kOk) put_raw(out.data, s, raw);
  return st;
}

CodecStatus put_integer(CanFrame& out, const SignalSpec& s, std::int64_t raw, CodecStatus so_far) {
  if (so_far != CodecStatus::kOk) return so_far;
  if (raw < s.raw_min || raw > s.raw_max) return CodecStatus::kOutOfRange;
  put_raw(out.data, s, raw);
  return CodecStatus::kOk;
}

// E2E-protected frames: the last byte is the CRC over the id and the bytes before it (e2e.hpp).
void seal(const MessageSpec& m, CanFrame& out) {
  if (m.e2e) out.data[m.dlc - 1U] = e2e::frame_crc(out.id, out.data.data(), out.dlc);
}

CodecStatus sealed(const MessageSpec& m, CanFrame& out, CodecStatus st) {
  if (st == CodecStatus::kOk) seal(m, out);
  return st;
}

// Check format/id/DLC (and the E2E CRC), extract and range-check every raw value; counts the outcome.
template <std::size_t N>
CodecStatus unpack(const CanFrame& f, const MessageSpec& m, std::array<std::int64_t, N>& raw,
                   DecodeCounters& counters) {
  CodecStatus st = check_frame(f, m);
  if (st == CodecStatus::kOk && m.e2e && f.data[m.dlc - 1U] != e2e::frame_crc(f.id, f.data.data(), f.dlc)) {
    st = CodecStatus::kBadCrc;
  }
  if (st == CodecStatus::kOk) {
    for (std::size_t i = 0; i < N && i < m.signal_count; ++i) {
      raw[i] = get_raw(f.data, m.signals[i]);
      if (raw[i] < m.signals[i].raw_min || raw[i] > m.signals[i].raw_max) st = CodecStatus::kOutOfRange;
    }
  }
  counters.count(st);
  return st;
}

const MessageSpec& message(std::uint32_t id) {
  // Only called with ids of the table.
  const MessageSpec* m = find_message(id);
  return m != nullptr ? *m : kMessages[0];
}

CodecStatus reject_id(DecodeCounters& counters) {
  counters.count(CodecStatus::kWrongId);
  return CodecStatus::kWrongId;
}

bool plain_data_frame(const CanFrame& f) { return !f.extended && !f.rtr && !f.error; }

}  // namespace

const MessageSpec* find_message(std::uint32_t id) {
  for (const MessageSpec& m : kMessages) {
    if (m.id == id) return &m;
  }
  return nullptr;
}

void DecodeCounters::count(CodecStatus s) {
  switch (s) {
    case CodecStatus::kOk:
      ++ok;
      break;
    case CodecStatus::kWrongId:
      ++wrong_id;
      break;
    case CodecStatus::kWrongFormat:
      ++wrong_format;
      break;
    case CodecStatus::kWrongDlc:
      ++wrong_dlc;
      break;
    case CodecStatus::kOutOfRange:
    case CodecStatus::kNotFinite:
      ++out_of_range;
      break;
    case CodecStatus::kBadCrc:
      ++bad_crc;
      break;
  }
}

void put_raw(Payload& data, const SignalSpec& s, std::int64_t raw) {
  const std::uint64_t mask = mask_of(s.length);
  std::uint64_t w = load_le(data);
  w &= ~(mask << s.start_bit);
  w |= (static_cast<std::uint64_t>(raw) & mask) << s.start_bit;
  store_le(data, w);
}

std::int64_t get_raw(const Payload& data, const SignalSpec& s) {
  const std::uint64_t mask = mask_of(s.length);
  const std::uint64_t v = (load_le(data) >> s.start_bit) & mask;
  if (s.is_signed && s.length < 64U && ((v >> (s.length - 1U)) & 1U) != 0U) {
    return static_cast<std::int64_t>(v | ~mask);  // sign-extend
  }
  return static_cast<std::int64_t>(v);
}

CodecStatus to_raw(const SignalSpec& s, double physical, std::int64_t& raw) {
  if (!std::isfinite(physical)) return CodecStatus::kNotFinite;
  const double x = (physical - s.offset) * static_cast<double>(s.scale);
  constexpr double kHalf = 0.5;
  if (!(x >= static_cast<double>(s.raw_min) - kHalf && x <= static_cast<double>(s.raw_max) + kHalf)) {
    return CodecStatus::kOutOfRange;
  }
  const std::int64_t r = std::llround(x);  // ties away from zero
  if (r < s.raw_min || r > s.raw_max) return CodecStatus::kOutOfRange;
  raw = r;
  return CodecStatus::kOk;
}

double to_physical(const SignalSpec& s, std::int64_t raw) {
  return static_cast<double>(raw) / static_cast<double>(s.scale) + s.offset;
}

double saturate(const SignalSpec& s, double physical) {
  if (std::isnan(physical)) return physical;
  const double lo = s.min_physical();
  const double hi = s.max_physical();
  return physical < lo ? lo : (physical > hi ? hi : physical);
}

double quantize(const SignalSpec& s, double physical) {
  std::int64_t raw = 0;
  if (to_raw(s, saturate(s, physical), raw) != CodecStatus::kOk) return physical;  // NaN stays NaN
  return to_physical(s, raw);
}

CodecStatus check_frame(const CanFrame& f, const MessageSpec& m) {
  if (!plain_data_frame(f)) return CodecStatus::kWrongFormat;
  if (f.id != m.id) return CodecStatus::kWrongId;
  if (f.dlc != m.dlc) return CodecStatus::kWrongDlc;
  return CodecStatus::kOk;
}

// --- encoders ---------------------------------------------------------------------------------------------
CodecStatus encode(const EStop& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdEStop);
  begin_frame(spec, out);
  const CodecStatus st = put_integer(out, spec.signals[0], static_cast<std::int64_t>(m.reason), CodecStatus::kOk);
  return sealed(spec, out, put_integer(out, spec.signals[1], m.counter, st));
}

CodecStatus encode(const EStopReset& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdEStopReset);
  begin_frame(spec, out);
  CodecStatus st = put_integer(out, spec.signals[0], kEStopResetKey, CodecStatus::kOk);
  st = put_integer(out, spec.signals[1], m.counter, st);
  return sealed(spec, out, put_integer(out, spec.signals[2], static_cast<std::int64_t>(m.nonce), st));
}

CodecStatus encode(const Sync& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdSync);
  begin_frame(spec, out);
  return put_integer(out, spec.signals[0], m.counter, CodecStatus::kOk);
}

CodecStatus encode(const MotorCommand& m, CanFrame& out) {
  if (m.motor != Motor::kRight && m.motor != Motor::kLeft) return CodecStatus::kWrongId;
  const MessageSpec& spec = message(kIdMotorCommandBase + static_cast<std::uint32_t>(m.motor));
  begin_frame(spec, out);
  CodecStatus st = put_physical(out, spec.signals[0], m.voltage_V, CodecStatus::kOk);
  st = put_integer(out, spec.signals[1], m.counter, st);
  return sealed(spec, out, put_integer(out, spec.signals[2], static_cast<std::int64_t>(m.mode), st));
}

CodecStatus encode(const MotorStatus& m, CanFrame& out) {
  if (m.motor != Motor::kRight && m.motor != Motor::kLeft) return CodecStatus::kWrongId;
  const MessageSpec& spec = message(kIdMotorStatusBase + static_cast<std::uint32_t>(m.motor));
  begin_frame(spec, out);
  CodecStatus st = put_integer(out, spec.signals[0], m.encoder_ticks, CodecStatus::kOk);
  st = put_physical(out, spec.signals[1], m.applied_voltage_V, st);
  st = put_integer(out, spec.signals[2], m.fault_bits, st);
  return put_integer(out, spec.signals[3], m.counter, st);
}

CodecStatus encode(const Heartbeat& m, CanFrame& out) {
  const std::uint32_t id = kIdHeartbeatBase + static_cast<std::uint32_t>(m.node);
  const MessageSpec* spec = find_message(id);
  if (spec == nullptr) return CodecStatus::kWrongId;
  begin_frame(*spec, out);
  return put_integer(out, spec->signals[0], static_cast<std::int64_t>(m.state), CodecStatus::kOk);
}

CodecStatus encode(const ConfigFingerprint& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdConfigFingerprint);
  begin_frame(spec, out);
  const CodecStatus st = put_integer(out, spec.signals[0], static_cast<std::int64_t>(m.crc), CodecStatus::kOk);
  return put_integer(out, spec.signals[1], m.rate_hz, st);
}

CodecStatus encode(const ResetChallenge& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdResetChallenge);
  begin_frame(spec, out);
  const CodecStatus st = put_integer(out, spec.signals[0], static_cast<std::int64_t>(m.nonce), CodecStatus::kOk);
  return put_integer(out, spec.signals[1], m.counter, st);
}

CodecStatus encode(const CommandMac& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdCommandMac);
  begin_frame(spec, out);
  const CodecStatus st = put_integer(out, spec.signals[0], m.counter, CodecStatus::kOk);
  return put_integer(out, spec.signals[1], static_cast<std::int64_t>(m.mac), st);
}

CodecStatus encode(const PoseXY& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdPoseXY);
  begin_frame(spec, out);
  CodecStatus st = put_physical(out, spec.signals[0], m.x_m, CodecStatus::kOk);
  st = put_physical(out, spec.signals[1], m.y_m, st);
  return sealed(spec, out, put_integer(out, spec.signals[2], m.counter, st));
}

CodecStatus encode(const PoseHeading& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdPoseHeading);
  begin_frame(spec, out);
  CodecStatus st = put_physical(out, spec.signals[0], m.phi_rad, CodecStatus::kOk);
  st = put_integer(out, spec.signals[1], m.counter, st);
  return sealed(spec, out, put_integer(out, spec.signals[2], m.quality_pct, st));
}

CodecStatus encode(const ControllerStatus& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdControllerStatus);
  begin_frame(spec, out);
  CodecStatus st = put_integer(out, spec.signals[0], static_cast<std::int64_t>(m.state), CodecStatus::kOk);
  st = put_integer(out, spec.signals[1], static_cast<std::int64_t>(m.reason), st);
  st = put_integer(out, spec.signals[2], m.counter, st);
  st = put_integer(out, spec.signals[3], m.missed_cycles, st);
  st = put_physical(out, spec.signals[4], m.exec_time_max_s, st);
  return put_physical(out, spec.signals[5], m.period_jitter_max_s, st);
}

CodecStatus encode(const ControllerErrors& m, CanFrame& out) {
  const MessageSpec& spec = message(kIdControllerErrors);
  begin_frame(spec, out);
  CodecStatus st = put_physical(out, spec.signals[0], m.error_x_m, CodecStatus::kOk);
  st = put_physical(out, spec.signals[1], m.error_y_m, st);
  st = put_physical(out, spec.signals[2], m.error_phi_rad, st);
  st = put_integer(out, spec.signals[3], m.counter, st);
  return put_integer(out, spec.signals[4], m.saturation_flags, st);
}

// --- decoders ---------------------------------------------------------------------------------------------
CodecStatus decode(const CanFrame& f, EStop& out, DecodeCounters& counters) {
  std::array<std::int64_t, 3> r{};
  const CodecStatus st = unpack(f, message(kIdEStop), r, counters);
  if (st == CodecStatus::kOk) {
    out.reason = static_cast<EStopReason>(r[0]);
    out.counter = static_cast<std::uint8_t>(r[1]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, EStopReset& out, DecodeCounters& counters) {
  std::array<std::int64_t, 4> r{};
  const CodecStatus st = unpack(f, message(kIdEStopReset), r, counters);  // the key's range is exactly 0xA5
  if (st == CodecStatus::kOk) {
    out.counter = static_cast<std::uint8_t>(r[1]);
    out.nonce = static_cast<std::uint32_t>(r[2]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, Sync& out, DecodeCounters& counters) {
  std::array<std::int64_t, 1> r{};
  const CodecStatus st = unpack(f, message(kIdSync), r, counters);
  if (st == CodecStatus::kOk) out.counter = static_cast<std::uint8_t>(r[0]);
  return st;
}

CodecStatus decode(const CanFrame& f, MotorCommand& out, DecodeCounters& counters) {
  if (f.id != kIdMotorCommandBase + 1 && f.id != kIdMotorCommandBase + 2) return reject_id(counters);
  std::array<std::int64_t, 4> r{};
  const CodecStatus st = unpack(f, message(f.id), r, counters);
  if (st == CodecStatus::kOk) {
    out.motor = static_cast<Motor>(f.id - kIdMotorCommandBase);
    out.voltage_V = to_physical(spec::kMotorCommand[0], r[0]);
    out.counter = static_cast<std::uint8_t>(r[1]);
    out.mode = static_cast<MotorMode>(r[2]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, MotorStatus& out, DecodeCounters& counters) {
  if (f.id != kIdMotorStatusBase + 1 && f.id != kIdMotorStatusBase + 2) return reject_id(counters);
  std::array<std::int64_t, 4> r{};
  const CodecStatus st = unpack(f, message(f.id), r, counters);
  if (st == CodecStatus::kOk) {
    out.motor = static_cast<Motor>(f.id - kIdMotorStatusBase);
    out.encoder_ticks = static_cast<std::int32_t>(r[0]);
    out.applied_voltage_V = to_physical(spec::kMotorStatus[1], r[1]);
    out.fault_bits = static_cast<std::uint8_t>(r[2]);
    out.counter = static_cast<std::uint8_t>(r[3]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, Heartbeat& out, DecodeCounters& counters) {
  constexpr std::uint32_t kFirst = kIdHeartbeatBase + static_cast<std::uint32_t>(NodeId::kDriverRight);
  constexpr std::uint32_t kLast = kIdHeartbeatBase + static_cast<std::uint32_t>(NodeId::kFirmware);
  if (f.id < kFirst || f.id > kLast) return reject_id(counters);
  std::array<std::int64_t, 1> r{};
  const CodecStatus st = unpack(f, message(f.id), r, counters);
  if (st == CodecStatus::kOk) {
    out.node = static_cast<NodeId>(f.id - kIdHeartbeatBase);
    out.state = static_cast<NodeState>(r[0]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, ConfigFingerprint& out, DecodeCounters& counters) {
  if (f.id != kIdConfigFingerprint) return reject_id(counters);
  std::array<std::int64_t, 2> r{};
  const CodecStatus st = unpack(f, message(kIdConfigFingerprint), r, counters);
  if (st == CodecStatus::kOk) {
    out.crc = static_cast<std::uint32_t>(r[0]);
    out.rate_hz = static_cast<std::uint16_t>(r[1]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, ResetChallenge& out, DecodeCounters& counters) {
  if (f.id != kIdResetChallenge) return reject_id(counters);
  std::array<std::int64_t, 2> r{};
  const CodecStatus st = unpack(f, message(kIdResetChallenge), r, counters);
  if (st == CodecStatus::kOk) {
    out.nonce = static_cast<std::uint32_t>(r[0]);
    out.counter = static_cast<std::uint8_t>(r[1]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, CommandMac& out, DecodeCounters& counters) {
  if (f.id != kIdCommandMac) return reject_id(counters);
  std::array<std::int64_t, 2> r{};
  const CodecStatus st = unpack(f, message(kIdCommandMac), r, counters);
  if (st == CodecStatus::kOk) {
    out.counter = static_cast<std::uint8_t>(r[0]);
    out.mac = static_cast<std::uint32_t>(r[1]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, PoseXY& out, DecodeCounters& counters) {
  std::array<std::int64_t, 4> r{};
  const CodecStatus st = unpack(f, message(kIdPoseXY), r, counters);
  if (st == CodecStatus::kOk) {
    out.x_m = to_physical(spec::kPoseXY[0], r[0]);
    out.y_m = to_physical(spec::kPoseXY[1], r[1]);
    out.counter = static_cast<std::uint8_t>(r[2]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, PoseHeading& out, DecodeCounters& counters) {
  std::array<std::int64_t, 4> r{};
  const CodecStatus st = unpack(f, message(kIdPoseHeading), r, counters);
  if (st == CodecStatus::kOk) {
    out.phi_rad = to_physical(spec::kPoseHeading[0], r[0]);
    out.counter = static_cast<std::uint8_t>(r[1]);
    out.quality_pct = static_cast<std::uint8_t>(r[2]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, ControllerStatus& out, DecodeCounters& counters) {
  std::array<std::int64_t, 6> r{};
  const CodecStatus st = unpack(f, message(kIdControllerStatus), r, counters);
  if (st == CodecStatus::kOk) {
    out.state = static_cast<SupervisorStateWire>(r[0]);
    out.reason = static_cast<FaultReasonWire>(r[1]);
    out.counter = static_cast<std::uint8_t>(r[2]);
    out.missed_cycles = static_cast<std::uint16_t>(r[3]);
    out.exec_time_max_s = to_physical(spec::kControllerStatus[4], r[4]);
    out.period_jitter_max_s = to_physical(spec::kControllerStatus[5], r[5]);
  }
  return st;
}

CodecStatus decode(const CanFrame& f, ControllerErrors& out, DecodeCounters& counters) {
  std::array<std::int64_t, 5> r{};
  const CodecStatus st = unpack(f, message(kIdControllerErrors), r, counters);
  if (st == CodecStatus::kOk) {
    out.error_x_m = to_physical(spec::kControllerErrors[0], r[0]);
    out.error_y_m = to_physical(spec::kControllerErrors[1], r[1]);
    out.error_phi_rad = to_physical(spec::kControllerErrors[2], r[2]);
    out.counter = static_cast<std::uint8_t>(r[3]);
    out.saturation_flags = static_cast<std::uint8_t>(r[4]);
  }
  return st;
}

MessageKind classify(const CanFrame& f) {
  if (f.extended) return MessageKind::kUnknown;
  switch (f.id) {
    case kIdEStop:
      return MessageKind::kEStop;
    case kIdEStopReset:
      return MessageKind::kEStopReset;
    case kIdSync:
      return MessageKind::kSync;
    case kIdMotorStatusBase + 1:
    case kIdMotorStatusBase + 2:
      return MessageKind::kMotorStatus;
    case kIdMotorCommandBase + 1:
    case kIdMotorCommandBase + 2:
      return MessageKind::kMotorCommand;
    case kIdPoseXY:
      return MessageKind::kPoseXY;
    case kIdPoseHeading:
      return MessageKind::kPoseHeading;
    case kIdControllerStatus:
      return MessageKind::kControllerStatus;
    case kIdControllerErrors:
      return MessageKind::kControllerErrors;
    case kIdConfigFingerprint:
      return MessageKind::kConfigFingerprint;
    case kIdResetChallenge:
      return MessageKind::kResetChallenge;
    case kIdCommandMac:
      return MessageKind::kCommandMac;
    case kIdHeartbeatBase + 1:
    case kIdHeartbeatBase + 2:
    case kIdHeartbeatBase + 3:
    case kIdHeartbeatBase + 4:
      return MessageKind::kHeartbeat;
    default:
      return MessageKind::kUnknown;
  }
}

}  // namespace wmr::hal::protocol
