#include "sim/plant.hpp"

#include <algorithm>
#include <cmath>

namespace wmr::sim {

namespace {

// One Euler or RK4 step of x' = rate(t, x) (the input held inside rate).
template <class Rate>
Vec5 rk_step(Integrator method, double t_s, const Vec5& x, double h_s, const Rate& rate) {
  const Vec5 k1 = rate(t_s, x);
  if (method == Integrator::kEuler) return x + h_s * k1;
  const Vec5 k2 = rate(t_s + 0.5 * h_s, x + (0.5 * h_s) * k1);
  const Vec5 k3 = rate(t_s + 0.5 * h_s, x + (0.5 * h_s) * k2);
  const Vec5 k4 = rate(t_s + h_s, x + h_s * k3);
  return x + (h_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace

Vec5 integrate_step(const PlantParams& p, const ModelOptions& o, Integrator method, double t_s, const Vec5& x,
                    const Vec2& u_as_V, double h_s) {
  return rk_step(method, t_s, x, h_s, [&](double t, const Vec5& xs) { return full_model_rate(p, o, t, xs, u_as_V); });
}

Vec5 integrate_step_torque(const PlantParams& p, const ModelOptions& o, Integrator method, double t_s, const Vec5& x,
                           const Vec2& tau_a_Nm, double h_s, double bus_limit_V) {
  return rk_step(method, t_s, x, h_s,
                 [&](double t, const Vec5& xs) { return torque_model_rate(p, o, t, xs, tau_a_Nm, bus_limit_V); });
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

template <class Step>
void Plant::integrate(double dt_s, const Step& step) {
  if (!(dt_s > 0.0)) return;
  const double step_s = options_.step_s > 0.0 ? options_.step_s : dt_s;
  // Equal sub-steps that end exactly at t + dt (the tolerance avoids an extra step from rounding).
  const auto n = static_cast<long>(std::max(1.0, std::ceil(dt_s / step_s - 1e-9)));
  const double h = dt_s / static_cast<double>(n);
  Vec5 x = (Vec5() << state_.q, state_.v).finished();
  const double t0 = state_.t_s;
  const double r = params_.wheel_radius_m;
  const double b = params_.half_track_m;
  for (long i = 0; i < n; ++i) {
    const Vec5 x0 = x;
    x = step(t0 + static_cast<double>(i) * h, x, h);
    // Wheel angles: X1 v (Eq. 48) at both ends of the sub-step, trapezoid rule.
    state_.wheel_rad[0] += 0.5 * h * ((x0(3) + b * x0(4)) + (x(3) + b * x(4))) / r;
    state_.wheel_rad[1] += 0.5 * h * ((x0(3) - b * x0(4)) + (x(3) - b * x(4))) / r;
  }
  state_.q = x.head<3>();
  state_.v = x.tail<2>();
  state_.t_s = t0 + dt_s;
}

Vec2 Plant::advance(double dt_s, const Vec2& u_cmd_V) {
  u_as_V_ = saturate(u_cmd_V);
  integrate(dt_s, [this](double t, const Vec5& x, double h) {
    return integrate_step(params_, options_.model, options_.integrator, t, x, u_as_V_, h);
  });
  return u_as_V_;
}

void Plant::advance_torque(double dt_s, const Vec2& tau_a_Nm, double bus_limit_V) {
  Vec2 tau = Vec2::Zero();
  for (int i = 0; i < 2; ++i) tau(i) = std::isfinite(tau_a_Nm(i)) ? tau_a_Nm(i) : 0.0;
  u_as_V_ = tau / params_.ka1_Nm_per_V;
  integrate(dt_s, [&](double t, const Vec5& x, double h) {
    return integrate_step_torque(params_, options_.model, options_.integrator, t, x, tau, h, bus_limit_V);
  });
}

Vec2 Plant::output() const {
  return control::lookahead_point(params_.geometry(), state_.q(0), state_.q(1), state_.q(2));
}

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
