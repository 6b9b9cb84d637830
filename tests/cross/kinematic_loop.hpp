// A trivial plant for tests that need the controller in a closed loop without the full emulator (sim/):
// differential-drive kinematics (Eq. 48) driven by wheels with first-order voltage-to-speed dynamics and
// the drivers' +-24 V clamp, integrated with forward Euler substeps. No heap, deterministic, header-only.
#pragma once

#include <algorithm>
#include <cmath>

#include "firmware/control/lookahead_output.hpp"
#include "firmware/control/measurement.hpp"
#include "firmware/control/types.hpp"

namespace wmr::cross {

struct KinematicPlantParams {
  control::RobotGeometry geometry{};    // Table I (r, b, L)
  double wheel_gain_radps_per_V = 0.5;  // steady-state wheel speed per volt
  double wheel_tau_s = 0.1;             // wheel speed time constant
  double u_max_V = 24.0;                // driver clamp
  int substeps = 10;                    // Euler substeps per control period
};

class KinematicPlant {
 public:
  KinematicPlant(const KinematicPlantParams& p, const control::Vec3& q0_m_rad) : p_(p), q_(q0_m_rad) {}

  // y = h(q) (Eq. 49) and phi: what the controller measures.
  [[nodiscard]] control::Measurement measure() const {
    control::Measurement m;
    m.y_m = control::lookahead_point(p_.geometry, q_(0), q_(1), q_(2));
    m.phi_rad = q_(2);
    return m;
  }

  // Advance by dt_s under the command u_V = [right, left] (clamped, zero-order hold).
  void advance(double dt_s, const control::Vec2& u_V) {
    const control::Vec2 u_sat{std::clamp(u_V(0), -p_.u_max_V, p_.u_max_V), std::clamp(u_V(1), -p_.u_max_V, p_.u_max_V)};
    const double h = dt_s / p_.substeps;
    const double r = p_.geometry.wheel_radius_m;
    const double b = p_.geometry.half_track_m;
    for (int i = 0; i < p_.substeps; ++i) {
      const double v_mps = 0.5 * r * (wheel_radps_(0) + wheel_radps_(1));  // Eq. 48
      const double w_radps = 0.5 * r / b * (wheel_radps_(0) - wheel_radps_(1));
      q_(0) += h * v_mps * std::cos(q_(2));
      q_(1) += h * v_mps * std::sin(q_(2));
      q_(2) += h * w_radps;
      wheel_radps_ += (h / p_.wheel_tau_s) * (p_.wheel_gain_radps_per_V * u_sat - wheel_radps_);
    }
  }

  [[nodiscard]] const control::Vec3& pose() const { return q_; }
  [[nodiscard]] const control::Vec2& wheel_speeds_radps() const { return wheel_radps_; }

 private:
  KinematicPlantParams p_;
  control::Vec3 q_;
  control::Vec2 wheel_radps_ = control::Vec2::Zero();
};

}  // namespace wmr::cross
