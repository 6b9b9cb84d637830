#include "firmware/drivers/native_profile.hpp"

#include <cmath>

namespace wmr::drivers {

namespace proto = hal::protocol;

namespace {

constexpr std::size_t kStatusCounterByte = 7;  // MotorStatus.StatusCounter: bits 56..63 (wmr.dbc)

[[nodiscard]] std::uint8_t counter8(std::uint64_t k) { return static_cast<std::uint8_t>(k & 0xFFU); }

}  // namespace

// MotorStatus c reports the output under the command of cycle c-1 (hal/protocol/README.md). A status whose
// c-1 is none of the kept commands (a counter ahead of every command sent: a command the firmware never
// sent was applied; or older than the history) is still compared, with every kept command: a voltage that is
// none of them (and not 0 V, the watchdog's and the start's output) is a mismatch whatever the counters say.
void NativeProfile::check_applied(std::size_t wheel, const proto::MotorStatus& m) {
  const auto c = static_cast<std::uint8_t>(m.counter - 1U);
  View& d = views_[wheel];
  auto note = [&](bool mismatch) {
    ++counters_.applied_checks;
    if (mismatch) {
      ++counters_.applied_mismatches;
      if (d.mismatch_run < kAppliedMismatchStatuses) ++d.mismatch_run;
    } else {
      d.mismatch_run = 0;
    }
  };
  for (const CommandSent& s : sent_) {
    if (!s.valid || s.counter != c) continue;
    note(std::fabs(m.applied_voltage_V - s.u_V[wheel]) > kAppliedTolerance_V);
    return;
  }
  if (std::fabs(m.applied_voltage_V) <= kAppliedTolerance_V) return;  // 0 V: the safe output, nothing to tie
  bool any = false;
  for (const CommandSent& s : sent_) {
    any = any || (s.valid && std::fabs(m.applied_voltage_V - s.u_V[wheel]) <= kAppliedTolerance_V);
  }
  ++counters_.applied_unmatched;
  note(!any);
}

bool NativeProfile::take(const hal::CanFrame& f, const RxContext& ctx, proto::DecodeCounters& decode) {
  switch (proto::classify(f)) {
    case proto::MessageKind::kMotorStatus: {
      ++counters_.frames_taken;
      proto::MotorStatus m;
      if (proto::decode(f, m, decode) == proto::CodecStatus::kOk) {
        const std::size_t i = m.motor == proto::Motor::kRight ? 0U : 1U;
        View& d = views_[i];
        d.status_seen = true;
        d.status_k = ctx.data_k(f, true, m.counter);
        d.fault_bits = m.fault_bits;
        d.applied_V = m.applied_voltage_V;
        d.ticks = m.encoder_ticks;
        check_applied(i, m);
      } else {
        ++counters_.frames_rejected;
      }
      return true;
    }
    case proto::MessageKind::kHeartbeat: {
      if (f.id != proto::kIdHeartbeatBase + 1 && f.id != proto::kIdHeartbeatBase + 2) return false;
      ++counters_.frames_taken;
      proto::Heartbeat m;
      if (proto::decode(f, m, decode) == proto::CodecStatus::kOk) {
        View& d = views_[m.node == proto::NodeId::kDriverRight ? 0U : 1U];
        d.heartbeat_seen = true;
        d.heartbeat_k = ctx.data_k(f, false, 0);
        d.state = m.state;
      } else {
        ++counters_.frames_rejected;
      }
      return true;
    }
    default:
      return false;
  }
}

std::size_t NativeProfile::emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out) {
  const std::uint8_t c = counter8(k);
  const proto::MotorMode mode = cmd.enable ? proto::MotorMode::kVoltage : proto::MotorMode::kOff;
  std::size_t n = 0;
  for (std::size_t i = 0; i < kWheels; ++i) {
    const proto::Motor motor = i == 0 ? proto::Motor::kRight : proto::Motor::kLeft;
    if (n >= out.size()) {
      ++counters_.frames_truncated;
      continue;
    }
    if (proto::encode(proto::MotorCommand{motor, cmd.u_V[i], c, mode}, out[n]) != proto::CodecStatus::kOk) {
      ++counters_.frames_truncated;
      continue;
    }
    ++n;
  }
  if (params_.auth != nullptr && params_.auth->keyed() && n == kWheels) {
    if (n < out.size() &&
        proto::encode(proto::CommandMac{c, params_.auth->mac(k, out[0], out[1])}, out[n]) == proto::CodecStatus::kOk) {
      ++n;
    } else {
      ++counters_.frames_truncated;
    }
  }
  counters_.frames_emitted += n;
  sent_[k % kCommandHistory] = CommandSent{true, c, {cmd.u_V[0], cmd.u_V[1]}};
  return n;
}

WheelHealth NativeProfile::health(std::size_t wheel, std::uint64_t k) const {
  const View& d = views_[wheel];
  WheelHealth h;
  h.status_age_cycles = age_cycles(d.status_seen, d.status_k, k);
  h.heartbeat_age_cycles = age_cycles(d.heartbeat_seen, d.heartbeat_k, k);
  h.operational = d.state == proto::NodeState::kOperational;
  h.enabled = h.operational && (d.fault_bits & proto::kFaultMask) == 0U;
  h.fault_bits = d.fault_bits;
  h.fault_code = d.fault_bits;
  h.applied_mismatch = d.mismatch_run >= kAppliedMismatchStatuses;
  h.applied_V = d.applied_V;
  h.position_valid = d.status_seen;
  h.position_rad = 0.0;  // ticks per revolution are the driver's (not on the wire): raw ticks only
  return h;
}

unsigned NativeProfile::answer_bits(const hal::CanFrame& f, std::uint64_t k) const {
  if (f.extended || f.rtr || f.error || f.dlc != hal::CanFrame::kMaxDlc) return 0U;
  if (f.data[kStatusCounterByte] != counter8(k)) return 0U;
  if (f.id == proto::kIdMotorStatusBase + 1) return 1U;
  if (f.id == proto::kIdMotorStatusBase + 2) return 2U;
  return 0U;
}

std::size_t NativeProfile::shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const {
  std::size_t n = 0;
  for (const proto::Motor m : {proto::Motor::kRight, proto::Motor::kLeft}) {
    if (n >= out.size()) break;
    if (proto::encode(proto::MotorCommand{m, 0.0, counter8(k), proto::MotorMode::kOff}, out[n]) ==
        proto::CodecStatus::kOk) {
      ++n;
    }
  }
  return n;
}

}  // namespace wmr::drivers
