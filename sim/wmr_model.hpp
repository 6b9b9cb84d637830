// The full WMR model the emulator integrates (Section 2.1 with the differential-drive matrices of
// Eq. 48) and the reduced input-output model of Section 2.2 (Eq. 8, M2/C2 of Eqs. 50-51, X2) for tests.
//   kinematics   q' = S(q) v                                              (Eq. 1)
//   dynamics     M1 v' + C1 v + Dm v + tau_d1 = B1 tau_a                  (Eq. 2, G1 = 0, Dm = 0)
//   motors       tau_a = Ka1 u_as - Ka2 X1 v                              (Eq. 3)
//   uncertainty  tau_d1 = D1 v + D2 sgn(v) + d(t)                         (Eq. 52)
// q = [x0_m, y0_m, phi_rad], v = [v1 linear m/s, v2 angular rad/s], u_as = saturated voltages [right, left].
#pragma once

#include <Eigen/Core>

#include "firmware/control/types.hpp"
#include "sim/plant_params.hpp"

namespace wmr::sim {

using control::Mat2;
using control::Vec2;
using control::Vec3;

// Plant state x = [x0, y0, phi, v1, v2].
using Vec5 = Eigen::Matrix<double, 5, 1>;

struct ModelOptions {
  bool disturbance = true;  // d(t) of Eq. 52
  bool friction = true;     // D1 v + D2 sgn(v) of Eq. 52
};

// Matrices of Eq. 48.
[[nodiscard]] Mat2 m1_matrix(const PlantParams& p);                        // diag(m, I)
[[nodiscard]] Mat2 c1_matrix(const PlantParams& p, double phi_dot_radps);  // [[0, mc d phi'], [-mc d phi', 0]]
[[nodiscard]] Mat2 x1_matrix(const PlantParams& p);                        // [[1/r, b/r], [1/r, -b/r]]
[[nodiscard]] Mat2 b1_matrix(const PlantParams& p);                        // X1^T

// tau_d1(t, v) of Eq. 52.
[[nodiscard]] Vec2 uncertainty_torque(const PlantParams& p, const ModelOptions& o, double t_s, const Vec2& v);

// tau_a of Eq. 3 for the saturated voltages u_as.
[[nodiscard]] Vec2 actuator_torque(const PlantParams& p, const Vec2& u_as_V, const Vec2& v);

// x' = f(t, x, u_as): Eqs. 1-3 and 52 with Eq. 48. u_as must already be saturated.
[[nodiscard]] Vec5 full_model_rate(const PlantParams& p, const ModelOptions& o, double t_s, const Vec5& x,
                                   const Vec2& u_as_V);
// x' = f(t, x) with the wheel torques tau_a given directly (Eqs. 1, 2, 52; no Eq. 3): a torque-source
// actuator (CiA 402 cyclic synchronous torque: the drive's current loop removes the back-EMF term Ka2 X1 v).
// bus_limit_V > 0: the drive's current loop can only use armature voltages |u| <= bus_limit_V, so the
// torque it realises is tau_a clamped to [-ka1 U - ka2 w, ka1 U - ka2 w] (w = X1 v, the wheel rate): exactly
// the target while the motor's back-EMF leaves headroom, voltage-limited (as Eq. 3 at |u| = U) near top speed.
[[nodiscard]] Vec5 torque_model_rate(const PlantParams& p, const ModelOptions& o, double t_s, const Vec5& x,
                                     const Vec2& tau_a_Nm, double bus_limit_V = 0.0);
// The torque such a drive realises for the target tau_a at velocity v (see above).
[[nodiscard]] Vec2 realised_torque(const PlantParams& p, const Vec2& tau_a_Nm, const Vec2& v, double bus_limit_V);

// Kinetic energy 0.5 v^T M1 v (J).
[[nodiscard]] double kinetic_energy_J(const PlantParams& p, const Vec2& v);

// ---- Reduced model (Section 2.2), y = h(q) of Eq. 49 ----
// J(q) of Eq. 7 and its time derivative J' = dJ/dphi phi'.
[[nodiscard]] Mat2 jacobian(const PlantParams& p, double phi_rad);
[[nodiscard]] Mat2 jacobian_rate(const PlantParams& p, double phi_rad, double phi_dot_radps);
// M2 = Ka1^-1 J^-T M1 J^-1 (Eq. 8), general formula and the closed form of Eq. 50.
[[nodiscard]] Mat2 m2_matrix(const PlantParams& p, double phi_rad);
[[nodiscard]] Mat2 m2_eq50(const PlantParams& p, double phi_rad);
// C2 = Ka1^-1 J^-T (C1(q, S J^-1 y') - M1 J^-1 J') J^-1 (Eq. 8), and the closed form of Eq. 51.
// phi' is taken from y' through v = J^-1 y'.
[[nodiscard]] Mat2 c2_matrix(const PlantParams& p, double phi_rad, const Vec2& y_dot);
[[nodiscard]] Mat2 c2_eq51(const PlantParams& p, double phi_rad, double phi_dot_radps);
// X2 = Ka1^-1 J^-T (Ka2 B1 X1 + Dm + D1) J^-1 (Eq. 8).
[[nodiscard]] Mat2 x2_matrix(const PlantParams& p, double phi_rad);
// B2 = J^-T B1 (Eq. 8).
[[nodiscard]] Mat2 b2_matrix(const PlantParams& p, double phi_rad);
// tau_d2 = Ka1^-1 J^-T (D2 sgn(J^-1 y') + d(t)) (Eq. 8).
[[nodiscard]] Vec2 tau_d2(const PlantParams& p, const ModelOptions& o, double t_s, double phi_rad, const Vec2& y_dot);
// y'' from Eq. 8: M2 y'' = B2 u_a - C2 y' - X2 y' - tau_d2 (G2 = 0).
[[nodiscard]] Vec2 reduced_model_accel(const PlantParams& p, const ModelOptions& o, double t_s, double phi_rad,
                                       const Vec2& y_dot, const Vec2& u_as_V);

}  // namespace wmr::sim
