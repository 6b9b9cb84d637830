#include "sim/drivers/vesc_node.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wmr::sim::drivers {

namespace v = wmr::hal::protocol::vesc;

namespace {
constexpr double kTimeEps_s = 1e-9;
constexpr double kStepsPerErev = 6.0;  // VESC tachometer: 6 steps per electrical revolution
constexpr double kRadpsToRpm = 60.0 / (2.0 * std::numbers::pi);

std::int16_t sat16(double x) {
  // The VESC casts (int16_t)(x * scale): truncation toward zero; saturate instead of wrapping.
  const double t = std::trunc(x);
  return static_cast<std::int16_t>(std::clamp(t, -32768.0, 32767.0));
}
std::int32_t sat32(double x) {
  const double t = std::trunc(x);
  return static_cast<std::int32_t>(std::clamp(t, -2147483648.0, 2147483647.0));
}
}  // namespace

VescNode::VescNode(const VescNodeOptions& options, const PlantParams& plant)
    : options_(options),
      emf_V_per_radps_(plant.ka2_Nms_per_rad / plant.ka1_Nm_per_V),
      r_a_ohm_(plant.ka2_Nms_per_rad / (plant.ka1_Nm_per_V * plant.ka1_Nm_per_V)),
      vin_V_(options.battery_V) {}

int VescNode::take(const hal::CanFrame& f) {
  if (!f.extended) {
    ++counters_.std_frames;
    return -1;
  }
  if (f.rtr || f.error) return -1;
  const auto id = static_cast<std::uint8_t>(f.id & 0xFFU);
  const std::uint32_t cmd = f.id >> 8U;
  if (cmd != v::kCmdSetDuty && cmd != v::kCmdSetCurrent) return -1;  // statuses (ours), other commands
  int wheel = -1;
  for (int i = 0; i < 2; ++i) {
    if (options_.ids[static_cast<std::size_t>(i)] == id) wheel = i;
  }
  if (id == v::kBroadcastId) wheel = 2;  // both
  if (wheel < 0) {
    ++counters_.foreign_id;
    return -1;
  }
  if (f.dlc < 4) {
    ++counters_.rejected;
    return -1;
  }
  const std::int32_t raw = v::get_be32(f.data.data());
  for (int i = 0; i < 2; ++i) {
    if (wheel != 2 && wheel != i) continue;
    Wheel& w = wheels_[static_cast<std::size_t>(i)];
    if (cmd == v::kCmdSetDuty) {
      double d = static_cast<double>(raw) / v::kDutyScale;
      if (std::fabs(d) > options_.max_duty) {
        d = std::copysign(options_.max_duty, d);
        ++counters_.duty_clamped;
      }
      w.pending_duty = d;
      w.pending_release = false;
    } else {
      if (raw != 0) ++counters_.unsupported;  // current control is not modelled: released
      w.pending_duty = 0.0;
      w.pending_release = true;
    }
    w.pending = true;
  }
  ++counters_.commands;
  return wheel == 2 ? 0 : wheel;
}

void VescNode::commit(int wheel, double t_s) {
  Wheel& w = wheels_[static_cast<std::size_t>(wheel)];
  if (!w.pending) return;
  w.duty = w.pending_duty;
  w.release = w.pending_release;
  w.last_cmd_t = t_s;
  w.pending = false;
}

bool VescNode::released(int wheel, double t_s) const {
  const Wheel& w = wheels_[static_cast<std::size_t>(wheel)];
  return w.release || t_s - w.last_cmd_t > options_.timeout_s + kTimeEps_s;
}

double VescNode::applied_V(int wheel, double t_s, double wheel_rate_radps) const {
  if (released(wheel, t_s)) return emf_V_per_radps_ * wheel_rate_radps;  // zero current: coasting
  return wheels_[static_cast<std::size_t>(wheel)].duty * vin_V_;
}

void VescNode::step(double t_s, double dt_s, const std::array<double, 2>& u_V,
                    const std::array<double, 2>& rate_radps) {
  double i_in_A = 0.0;
  for (int i = 0; i < 2; ++i) {
    Wheel& w = wheels_[static_cast<std::size_t>(i)];
    w.tacho +=
        rate_radps[static_cast<std::size_t>(i)] * dt_s / (2.0 * std::numbers::pi) * kErpmPerWheelRpm * kStepsPerErev;
    const bool rel = released(i, t_s);
    w.i_a_A = rel ? 0.0
                  : (u_V[static_cast<std::size_t>(i)] - emf_V_per_radps_ * rate_radps[static_cast<std::size_t>(i)]) /
                        r_a_ohm_;
    if (!rel) i_in_A += w.duty * w.i_a_A;
  }
  const double v_next =
      options_.battery_V - options_.drain_V_per_s * (t_s + dt_s) - options_.internal_resistance_ohm * i_in_A;
  vin_V_ = std::max(options_.min_V, v_next);
}

void VescNode::status_frames(double t_s, const std::array<double, 2>& rate_radps, std::vector<hal::CanFrame>& out) {
  for (int i = 0; i < 2; ++i) {
    Wheel& w = wheels_[static_cast<std::size_t>(i)];
    const std::uint8_t id = options_.ids[static_cast<std::size_t>(i)];
    const double erpm = rate_radps[static_cast<std::size_t>(i)] * kRadpsToRpm * kErpmPerWheelRpm;
    const bool rel = released(i, t_s);
    if (rel && w.last_cmd_t > -1e299 && t_s - w.last_cmd_t > options_.timeout_s + kTimeEps_s) ++counters_.timeouts;
    hal::CanFrame s1;
    s1.id = v::frame_id(v::kCmdStatus, id);
    s1.extended = true;
    s1.dlc = 8;
    v::put_be32(s1.data.data(), sat32(erpm));
    v::put_be16(s1.data.data() + 4, sat16(w.i_a_A * v::kStatusCurrentScale));
    v::put_be16(s1.data.data() + 6, sat16((rel ? 0.0 : w.duty) * v::kStatusDutyScale));
    out.push_back(s1);
    hal::CanFrame s4;
    s4.id = v::frame_id(v::kCmdStatus4, id);
    s4.extended = true;
    s4.dlc = 8;
    v::put_be16(s4.data.data(), sat16(25.0 * v::kTempScale));      // FET 25 degC (not modelled)
    v::put_be16(s4.data.data() + 2, sat16(25.0 * v::kTempScale));  // motor 25 degC (not modelled)
    v::put_be16(s4.data.data() + 4, sat16((rel ? 0.0 : w.duty * w.i_a_A) * v::kInCurrentScale));
    v::put_be16(s4.data.data() + 6, 0);
    out.push_back(s4);
  }
  for (int i = 0; i < 2; ++i) {
    Wheel& w = wheels_[static_cast<std::size_t>(i)];
    hal::CanFrame s5;
    s5.id = v::frame_id(v::kCmdStatus5, options_.ids[static_cast<std::size_t>(i)]);
    s5.extended = true;
    s5.dlc = 8;
    v::put_be32(s5.data.data(), w.tacho_external ? w.tacho_counts : sat32(w.tacho));
    v::put_be16(s5.data.data() + 4, sat16(vin_V_ * v::kVinScale));
    v::put_be16(s5.data.data() + 6, 0);
    out.push_back(s5);
  }
  last_status_t_ = t_s;
}

}  // namespace wmr::sim::drivers
