#include "sim/plant.hpp"

#include <algorithm>
#include <cmath>

namespace wmr::sim {

Vec5 integrate_step(const PlantParams& p, const ModelOptions& o, Integrator method, double t_s, const Vec5& x,
                    const Vec2& u_as_V, double h_s) {
  const Vec5 k1 = full_model_rate(p, o, t_s, x, u_as_V);
  if (method == Integrator::kEuler) return x + h_s * k1;
  const Vec5 k2 = full_model_rate(p, o, t_s + 0.5 * h_s, x + (0.5 * h_s) * k1, u_as_V);
  const Vec5 k3 = full_model_rate(p, o, t_s + 0.5 * h_s, x + (0.5 * h_s) * k2, u_as_V);
  const Vec5 k4 = full_model_rate(p, o, t_s + h_s, x + h_s * k3, u_as_V);
  return x + (h_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

Vec5 integrate_step_torque(const PlantParams& p, const ModelOptions& o, Integrator method, double t_s, const Vec5& x,
                           const Vec2& tau_a_Nm, double h_s, double bus_limit_V) {
  const double U = bus_limit_V;
  const Vec5 k1 = torque_model_rate(p, o, t_s, x, tau_a_Nm, U);
  if (method == Integrator::kEuler) return x + h_s * k1;
  const Vec5 k2 = torque_model_rate(p, o, t_s + 0.5 * h_s, x + (0.5 * h_s) * k1, tau_a_Nm, U);
  const Vec5 k3 = torque_model_rate(p, o, t_s + 0.5 * h_s, x + (0.5 * h_s) * k2, tau_a_Nm, U);
  const Vec5 k4 = torque_model_rate(p, o, t_s + h_s, x + h_s * k3, tau_a_Nm, U);
  return x + (h_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

Plant::Plant(const PlantParams& params, const PlantOptions& options, const Vec3& initial_pose)
    : params_(params), options_(options), rng_(options.seed) {
  state_.q = initial_pose;
}

Vec2 Plant::saturate(const Vec2& u_cmd_V) const {
  Vec2 u = Vec2::Zero();
  for (int i = 0; i < 2; ++i) {
    const double c = u_cmd_V(i);
    u(i) = std::isfinite(c) ? std::clamp(c, -params_.u_max_V, params_.u_max_V) : 0.0;
  }
  return u;
}

Vec2 Plant::advance(double dt_s, const Vec2& u_cmd_V) {
  u_as_V_ = saturate(u_cmd_V);
  if (!(dt_s > 0.0)) return u_as_V_;
  const double step = options_.step_s > 0.0 ? options_.step_s : dt_s;
  // Equal sub-steps that end exactly at t + dt (the tolerance avoids an extra step from rounding).
  const auto n = static_cast<long>(std::max(1.0, std::ceil(dt_s / step - 1e-9)));
  const double h = dt_s / static_cast<double>(n);
  Vec5 x;
  x << state_.q, state_.v;
  const double t0 = state_.t_s;
  for (long i = 0; i < n; ++i) {
    x = integrate_step(params_, options_.model, options_.integrator, t0 + static_cast<double>(i) * h, x, u_as_V_, h);
  }
  state_.q = x.head<3>();
  state_.v = x.tail<2>();
  state_.t_s = t0 + dt_s;
  return u_as_V_;
}

void Plant::advance_torque(double dt_s, const Vec2& tau_a_Nm, double bus_limit_V) {
  Vec2 tau = Vec2::Zero();
  for (int i = 0; i < 2; ++i) tau(i) = std::isfinite(tau_a_Nm(i)) ? tau_a_Nm(i) : 0.0;
  u_as_V_ = tau / params_.ka1_Nm_per_V;
  if (!(dt_s > 0.0)) return;
  const double step = options_.step_s > 0.0 ? options_.step_s : dt_s;
  const auto n = static_cast<long>(std::max(1.0, std::ceil(dt_s / step - 1e-9)));
  const double h = dt_s / static_cast<double>(n);
  Vec5 x;
  x << state_.q, state_.v;
  const double t0 = state_.t_s;
  for (long i = 0; i < n; ++i) {
    x = integrate_step_torque(params_, options_.model, options_.integrator, t0 + static_cast<double>(i) * h, x, tau, h,
                              bus_limit_V);
  }
  state_.q = x.head<3>();
  state_.v = x.tail<2>();
  state_.t_s = t0 + dt_s;
}

Vec2 Plant::output() const { return control::lookahead_point(params_.geometry(), state_.q(0), state_.q(1), state_.q(2)); }

control::Measurement Plant::measure() {
  control::Measurement m;
  const Vec2 y = output();
  const double nx = rng_.normal(params_.noise_sigma_m);
  const double ny = rng_.normal(params_.noise_sigma_m);
  m.y_m = y + Vec2{nx, ny};
  m.phi_rad = state_.q(2) + rng_.normal(params_.heading_noise_sigma_rad);
  return m;
}

}  // namespace wmr::sim
