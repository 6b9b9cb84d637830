#include "firmware/drivers/vesc_profile.hpp"

#include <cmath>

namespace wmr::drivers {

namespace {
constexpr std::uint32_t kIdByteMask = 0xFFU;
constexpr std::uint8_t kStatusDlc = 8;
constexpr std::uint8_t kUndervoltageBit = hal::protocol::kFaultUndervoltage;
constexpr std::uint8_t kVinImplausibleBit = hal::protocol::kFaultInternal;  // V_in implausible / disagreeing
}  // namespace

int VescProfile::wheel_of(std::uint8_t vesc_id) const {
  for (std::size_t i = 0; i < kWheels; ++i) {
    if (params_.ids[i] == vesc_id) return static_cast<int>(i);
  }
  return -1;
}

double VescProfile::input_voltage_V(std::size_t wheel) const {
  // The VESC sends (int16_t)(V_in * 10): truncated, so the true V_in lies in [reported, reported + 0.1 V).
  // The middle of that interval halves the worst error and removes the bias (u_a applied never always high).
  constexpr double kHalfLsb_V = 0.5 / vesc::kVinScale;
  const View& v = views_[wheel];
  const double vin_V = v.vin_seen && v.vin_V > 0.0 ? v.vin_V + kHalfLsb_V : params_.nominal_V;
  // Clamped to the configured battery range: a forged V_in never makes a duty above u_a / min_input_V.
  const double lo_V = params_.min_input_V > kVinFloor_V ? params_.min_input_V : kVinFloor_V;
  const double hi_V = params_.max_input_V > lo_V ? params_.max_input_V : lo_V;
  return vin_V < lo_V ? lo_V : (vin_V > hi_V ? hi_V : vin_V);
}

void VescProfile::check_duty(std::size_t wheel, double duty_now, std::uint64_t k) {
  View& v = views_[wheel];
  bool match = std::fabs(duty_now) <= kDutyTolerance;  // released / timed out: 0, always the safe side
  const std::size_t n = sent_count_ < kDutyHistory ? sent_count_ : kDutyHistory;
  for (std::size_t j = 0; j < n && !match; ++j) match = std::fabs(duty_now - sent_duty_[j][wheel]) <= kDutyTolerance;
  ++counters_.applied_checks;
  if (match) {
    // A matching STATUS in the cycle of a mismatching one does not clear it: a third node's STATUS with
    // our duty beside the VESC's own does not hide what the VESC applies.
    if (!(v.mismatch_seen && v.mismatch_k == k)) v.duty_mismatch_run = 0;
  } else {
    ++counters_.applied_mismatches;
    if (v.duty_mismatch_run < kDutyMismatchStatuses && !(v.mismatch_seen && v.mismatch_k == k)) ++v.duty_mismatch_run;
    v.mismatch_seen = true;
    v.mismatch_k = k;
  }
}

bool VescProfile::take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& /*decode*/) {
  if (!f.extended) {
    ++counters_.frames_std_ignored;
    return false;
  }
  if (f.rtr || f.error) return false;
  const auto vesc_id = static_cast<std::uint8_t>(f.id & kIdByteMask);
  const std::uint32_t command = f.id >> 8U;
  if (command != vesc::kCmdStatus && command != vesc::kCmdStatus4 && command != vesc::kCmdStatus5) {
    return false;  // commands (ours or another master's) and status messages we do not use
  }
  const int w = wheel_of(vesc_id);
  if (w < 0) {
    ++counters_.frames_foreign_id;
    return false;
  }
  ++counters_.frames_taken;
  if (f.dlc != kStatusDlc) {
    ++counters_.frames_rejected;
    return true;
  }
  View& v = views_[static_cast<std::size_t>(w)];
  const std::uint8_t* d = f.data.data();
  if (command == vesc::kCmdStatus) {
    v.erpm = vesc::get_be32(d);
    v.current_A = static_cast<double>(vesc::get_be16(d + 4)) / vesc::kStatusCurrentScale;
    v.duty_now = static_cast<double>(vesc::get_be16(d + 6)) / vesc::kStatusDutyScale;
    check_duty(static_cast<std::size_t>(w), v.duty_now, ctx.k);
  } else if (command == vesc::kCmdStatus4) {
    v.temp_fet_degC = static_cast<double>(vesc::get_be16(d)) / vesc::kTempScale;
    v.temp_motor_degC = static_cast<double>(vesc::get_be16(d + 2)) / vesc::kTempScale;
    v.current_in_A = static_cast<double>(vesc::get_be16(d + 4)) / vesc::kInCurrentScale;
  } else {
    const double vin_V = static_cast<double>(vesc::get_be16(d + 4)) / vesc::kVinScale;
    if (vin_V < 0.0) {  // a negative input voltage is a broken frame: rejected, V_in kept
      ++counters_.frames_rejected;
      return true;
    }
    v.tacho = vesc::get_be32(d);
    v.vin_reported_V = vin_V;
    const bool in_range = vin_V >= params_.min_input_V && vin_V <= params_.max_input_V;
    const bool small_step = !v.vin_seen || std::fabs(vin_V - v.vin_V) <= params_.vin_step_max_V;
    if (in_range && small_step) {
      v.vin_V = vin_V;
      v.vin_seen = true;
      v.vin_implausible_run = 0;
    } else {
      ++counters_.vin_implausible;
      if (v.vin_implausible_run < kVinImplausibleRun) ++v.vin_implausible_run;
    }
  }
  const std::int64_t dk = ctx.data_k(f, false, 0);
  if (!v.seen || dk > v.status_k) v.status_k = dk;
  v.seen = true;
  return true;
}

std::size_t VescProfile::emit(std::uint64_t /*k*/, const DriverCommand& cmd, std::span<hal::CanFrame> out) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < kWheels; ++i) {
    hal::CanFrame f;
    double duty = 0.0;
    if (cmd.enable && std::isfinite(cmd.u_V[i])) {
      // u_a = duty * V_in  ->  duty = u_a / V_in, clamped to the configured maximum.
      duty = cmd.u_V[i] / input_voltage_V(i);
      if (duty > params_.max_duty || duty < -params_.max_duty) {
        duty = duty > 0.0 ? params_.max_duty : -params_.max_duty;
        ++counters_.duty_clamped;
      }
      const auto raw = static_cast<std::int32_t>(std::lround(duty * vesc::kDutyScale));
      f = vesc::command_frame(vesc::kCmdSetDuty, params_.ids[i], raw);
      duty = static_cast<double>(raw) / vesc::kDutyScale;
    } else {
      f = vesc::command_frame(vesc::kCmdSetCurrent, params_.ids[i], 0);  // release: the motor coasts
    }
    last_duty_[i] = duty;
    if (n >= out.size()) {
      ++counters_.frames_truncated;
      continue;
    }
    out[n++] = f;
  }
  counters_.frames_emitted += n;
  sent_duty_[sent_count_ % kDutyHistory] = last_duty_;
  ++sent_count_;
  return n;
}

WheelHealth VescProfile::health(std::size_t wheel, std::uint64_t k) const {
  const View& v = views_[wheel];
  WheelHealth h;
  h.status_age_cycles = age_cycles(v.seen, v.status_k, k);
  h.heartbeat_age_cycles = h.status_age_cycles;  // no heartbeat: the status stream is the liveness
  h.operational = true;                          // a VESC has no NMT state; lost = stale status
  h.enabled = v.seen && v.duty_now != 0.0;
  if (params_.min_input_V > 0.0 && v.vin_seen && v.vin_V < params_.min_input_V) h.fault_bits |= kUndervoltageBit;
  if (params_.min_input_V > 0.0 && v.vin_implausible_run >= kVinImplausibleRun &&
      v.vin_reported_V < params_.min_input_V) {
    h.fault_bits |= kUndervoltageBit;  // the VESC says undervoltage: believed as a fault, not for the duty
  }
  const View& other = views_[1U - wheel];
  const bool disagree = v.vin_seen && other.vin_seen && std::fabs(v.vin_V - other.vin_V) > params_.vin_agree_V;
  if (v.vin_implausible_run >= kVinImplausibleRun || disagree) h.fault_bits |= kVinImplausibleBit;
  h.applied_mismatch = v.duty_mismatch_run >= kDutyMismatchStatuses;
  h.fault_code = h.fault_bits;
  h.bus_voltage_valid = v.vin_seen;
  h.bus_voltage_V = v.vin_V;
  h.applied_V = v.duty_now * input_voltage_V(wheel);
  return h;
}

unsigned VescProfile::answer_bits(const hal::CanFrame& f, std::uint64_t /*k*/) const {
  if (!f.extended || f.rtr || f.error || f.dlc != kStatusDlc || (f.id >> 8U) != vesc::kCmdStatus5) return 0U;
  const int w = wheel_of(static_cast<std::uint8_t>(f.id & kIdByteMask));
  return w < 0 ? 0U : 1U << static_cast<unsigned>(w);
}

std::size_t VescProfile::shutdown(std::uint64_t /*k*/, std::span<hal::CanFrame> out) const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < kWheels && n < out.size(); ++i) {
    out[n++] = vesc::command_frame(vesc::kCmdSetCurrent, params_.ids[i], 0);
  }
  return n;
}

}  // namespace wmr::drivers
