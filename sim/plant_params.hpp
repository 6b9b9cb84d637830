// Physical parameters of the emulated differential-drive WMR (Tables I and II) and of its
// environment (Eq. 52 uncertainty, driver saturation, localisation noise). Defaults are the paper's.
// Wheel order everywhere: index 0 = right wheel, index 1 = left wheel (rows of X1, Eq. 48).
#pragma once

#include <cstdint>
#include <string>

#include "firmware/control/lookahead_output.hpp"

namespace wmr::sim {

struct PlantParams {
  // Table I.
  double wheel_radius_m = 0.1;         // r
  double half_track_m = 0.3;           // b (2b = 0.6 m)
  double com_offset_m = 0.05;          // d, distance of P_C from P_0
  double lookahead_m = 0.15;           // L (output point, Eq. 49)
  double platform_mass_kg = 10.0;      // m_c
  double wheel_mass_kg = 0.2;          // m_w (each wheel plus its rotor)
  double platform_inertia_kgm2 = 3.0;  // I_c about P_C
  double wheel_inertia_kgm2 = 0.006;   // I_m (each wheel and rotor about a wheel diameter)

  // Table II: tau_a = Ka1 u_as - Ka2 X1 v (Eq. 3), Ka1 = ka1 I, Ka2 = ka2 I.
  double ka1_Nm_per_V = 1.92;     // n k_tau / r_a
  double ka2_Nms_per_rad = 1.84;  // n k_b k_a1

  // Motor driver: |u_as| <= u_max (Section 4.2).
  double u_max_V = 24.0;

  // Eq. 52: tau_d1 = D1 v + D2 sgn(v) + d(t), D1 = viscous I, D2 = coulomb I,
  // d(t) = amp [sin(w t + phase), sin(w t + phase)]^T (the paper: phase 0).
  double viscous_friction = 0.8;  // D1 diagonal (N s/m on v1, N m s/rad on v2, as in the paper)
  double coulomb_friction = 0.5;  // D2 diagonal
  double disturbance_amp = 10.0;  // amplitude of d(t)
  double disturbance_omega_radps = 0.05;
  double disturbance_phase_rad = 0.0;  // sin(w t + 0) is sin(w t) bit for bit

  // Localisation: y = h(q) + N(0, sigma^2) per axis; heading phi + N(0, sigma_phi^2).
  double noise_sigma_m = 1e-3;
  double heading_noise_sigma_rad = 0.0;

  // m = m_c + 2 m_w (Section 4.1).
  [[nodiscard]] double total_mass_kg() const { return platform_mass_kg + 2.0 * wheel_mass_kg; }
  // I = I_c + 2 I_m + m_c d^2 + 2 m_w b^2 (Section 4.1).
  [[nodiscard]] double total_inertia_kgm2() const {
    return platform_inertia_kgm2 + 2.0 * wheel_inertia_kgm2 + platform_mass_kg * com_offset_m * com_offset_m +
           2.0 * wheel_mass_kg * half_track_m * half_track_m;
  }
  [[nodiscard]] control::RobotGeometry geometry() const {
    return control::RobotGeometry{wheel_radius_m, half_track_m, lookahead_m};
  }
};

// Scale masses, inertias, motor constants and friction by (1 + pct/100): the controller's nominal view
// of the robot (the paper's values) is then wrong by pct percent. Geometry (r, b, L) is left alone: the
// controller uses it directly and the mismatch is about dynamics.
[[nodiscard]] PlantParams with_mismatch(const PlantParams& p, double pct);

}  // namespace wmr::sim
