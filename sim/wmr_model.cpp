#include "sim/wmr_model.hpp"

#include <Eigen/LU>
#include <cmath>

namespace wmr::sim {

namespace {
double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }
}  // namespace

Mat2 m1_matrix(const PlantParams& p) {
  return (Mat2() << p.total_mass_kg(), 0.0, 0.0, p.total_inertia_kgm2()).finished();
}

Mat2 c1_matrix(const PlantParams& p, double phi_dot_radps) {
  const double k = p.platform_mass_kg * p.com_offset_m * phi_dot_radps;
  return (Mat2() << 0.0, k, -k, 0.0).finished();
}

Mat2 x1_matrix(const PlantParams& p) {
  const double inv_r = 1.0 / p.wheel_radius_m;
  return (Mat2() << inv_r, p.half_track_m * inv_r,  // right wheel
          inv_r, -p.half_track_m * inv_r)           // left wheel
      .finished();
}

Mat2 b1_matrix(const PlantParams& p) { return x1_matrix(p).transpose(); }

Vec2 uncertainty_torque(const PlantParams& p, const ModelOptions& o, double t_s, const Vec2& v) {
  Vec2 tau = Vec2::Zero();
  if (o.friction) {
    tau += p.viscous_friction * v + p.coulomb_friction * Vec2{sgn(v(0)), sgn(v(1))};
  }
  if (o.disturbance) {
    const double d = p.disturbance_amp * std::sin(p.disturbance_omega_radps * t_s + p.disturbance_phase_rad);
    tau += Vec2{d, d};
  }
  return tau;
}

Vec2 actuator_torque(const PlantParams& p, const Vec2& u_as_V, const Vec2& v) {
  return p.ka1_Nm_per_V * u_as_V - p.ka2_Nms_per_rad * (x1_matrix(p) * v);  // Eq. 3
}

Vec5 full_model_rate(const PlantParams& p, const ModelOptions& o, double t_s, const Vec5& x, const Vec2& u_as_V) {
  const Vec2 v{x(3), x(4)};
  return torque_model_rate(p, o, t_s, x, actuator_torque(p, u_as_V, v));
}

Vec2 realised_torque(const PlantParams& p, const Vec2& tau_a_Nm, const Vec2& v, double bus_limit_V) {
  if (!(bus_limit_V > 0.0)) return tau_a_Nm;
  const Vec2 emf = p.ka2_Nms_per_rad * (x1_matrix(p) * v);  // Ka2 X1 v (Eq. 3)
  Vec2 tau = tau_a_Nm;
  for (int i = 0; i < 2; ++i) {
    const double lo = -p.ka1_Nm_per_V * bus_limit_V - emf(i);
    const double hi = p.ka1_Nm_per_V * bus_limit_V - emf(i);
    tau(i) = tau(i) < lo ? lo : (tau(i) > hi ? hi : tau(i));
  }
  return tau;
}

Vec5 torque_model_rate(const PlantParams& p, const ModelOptions& o, double t_s, const Vec5& x, const Vec2& tau_a_Nm,
                       double bus_limit_V) {
  const double phi = x(2);
  const Vec2 v{x(3), x(4)};
  const Vec2 tau = bus_limit_V > 0.0 ? realised_torque(p, tau_a_Nm, v, bus_limit_V) : tau_a_Nm;
  // Eq. 2 solved for v' (M1 is diagonal): v' = M1^-1 (B1 tau_a - C1 v - tau_d1).
  const Vec2 rhs = b1_matrix(p) * tau - c1_matrix(p, v(1)) * v - uncertainty_torque(p, o, t_s, v);
  return (Vec5() << std::cos(phi) * v(0),  // Eq. 1, S(q) of Eq. 48
          std::sin(phi) * v(0), v(1), rhs(0) / p.total_mass_kg(), rhs(1) / p.total_inertia_kgm2())
      .finished();
}

double kinetic_energy_J(const PlantParams& p, const Vec2& v) { return 0.5 * v.dot(m1_matrix(p) * v); }

Mat2 jacobian(const PlantParams& p, double phi_rad) { return control::output_jacobian(p.geometry(), phi_rad); }

Mat2 jacobian_rate(const PlantParams& p, double phi_rad, double phi_dot_radps) {
  const double c = std::cos(phi_rad);
  const double s = std::sin(phi_rad);
  const double l = p.lookahead_m;
  return phi_dot_radps * (Mat2() << -s, -l * c, c, -l * s).finished();
}

Mat2 m2_matrix(const PlantParams& p, double phi_rad) {
  const Mat2 j_inv = jacobian(p, phi_rad).inverse();
  return (j_inv.transpose() * m1_matrix(p) * j_inv) / p.ka1_Nm_per_V;
}

Mat2 m2_eq50(const PlantParams& p, double phi_rad) {
  const double m = p.total_mass_kg();
  const double il2 = p.total_inertia_kgm2() / (p.lookahead_m * p.lookahead_m);
  const double c2 = std::cos(phi_rad) * std::cos(phi_rad);
  const double off = 0.5 * (m - il2) * std::sin(2.0 * phi_rad);
  return (Mat2() << m * c2 + il2 * (1.0 - c2), off, off, il2 * c2 + m * (1.0 - c2)).finished() / p.ka1_Nm_per_V;
}

Mat2 c2_matrix(const PlantParams& p, double phi_rad, const Vec2& y_dot) {
  const Mat2 j_inv = jacobian(p, phi_rad).inverse();
  const double phi_dot = (j_inv * y_dot)(1);  // v = J^-1 y'
  const Mat2 inner = c1_matrix(p, phi_dot) - m1_matrix(p) * j_inv * jacobian_rate(p, phi_rad, phi_dot);
  return (j_inv.transpose() * inner * j_inv) / p.ka1_Nm_per_V;
}

Mat2 c2_eq51(const PlantParams& p, double phi_rad, double phi_dot_radps) {
  const double m = p.total_mass_kg();
  const double il2 = p.total_inertia_kgm2() / (p.lookahead_m * p.lookahead_m);
  const double s = std::sin(phi_rad);
  const double c = std::cos(phi_rad);
  const double w = phi_dot_radps;
  const double mcd_l = p.platform_mass_kg * p.com_offset_m / p.lookahead_m;
  const double diag = 0.5 * w * std::sin(2.0 * phi_rad) * (m - il2);
  return (Mat2() << -diag, m * w * c * c + il2 * w * s * s + mcd_l * w, -m * w * s * s - il2 * w * c * c - mcd_l * w,
          diag)
             .finished() /
         p.ka1_Nm_per_V;
}

Mat2 x2_matrix(const PlantParams& p, double phi_rad) {
  const Mat2 j_inv = jacobian(p, phi_rad).inverse();
  const Mat2 inner = p.ka2_Nms_per_rad * b1_matrix(p) * x1_matrix(p) + p.viscous_friction * Mat2::Identity();  // Dm = 0
  return (j_inv.transpose() * inner * j_inv) / p.ka1_Nm_per_V;
}

Mat2 b2_matrix(const PlantParams& p, double phi_rad) {
  return jacobian(p, phi_rad).inverse().transpose() * b1_matrix(p);
}

Vec2 tau_d2(const PlantParams& p, const ModelOptions& o, double t_s, double phi_rad, const Vec2& y_dot) {
  const Mat2 j_inv = jacobian(p, phi_rad).inverse();
  const Vec2 v = j_inv * y_dot;
  Vec2 t = Vec2::Zero();
  if (o.friction) t += p.coulomb_friction * Vec2{sgn(v(0)), sgn(v(1))};
  if (o.disturbance) {
    const double d = p.disturbance_amp * std::sin(p.disturbance_omega_radps * t_s + p.disturbance_phase_rad);
    t += Vec2{d, d};
  }
  return (j_inv.transpose() * t) / p.ka1_Nm_per_V;
}

Vec2 reduced_model_accel(const PlantParams& p, const ModelOptions& o, double t_s, double phi_rad, const Vec2& y_dot,
                         const Vec2& u_as_V) {
  // X2 carries D1 only when friction is on.
  Mat2 x2 = x2_matrix(p, phi_rad);
  if (!o.friction) {
    PlantParams q = p;
    q.viscous_friction = 0.0;
    x2 = x2_matrix(q, phi_rad);
  }
  const Vec2 rhs = b2_matrix(p, phi_rad) * u_as_V - c2_matrix(p, phi_rad, y_dot) * y_dot - x2 * y_dot -
                   tau_d2(p, o, t_s, phi_rad, y_dot);
  return m2_matrix(p, phi_rad).inverse() * rhs;
}

}  // namespace wmr::sim
