// The paper's simulation scenarios (Section 4): initial pose, run length and controller gains.
//   fig3: Section 4.2 (Fig. 3): x0 = 15 m, y0 = 12 m, phi = -pi/6; SOFBC gains SofbcGains::paper_fig3()
//   s1:   Section 4.3.1 Scenario 1: (50 m, 20 m, -pi); SofbcGains::paper_comparison(), OfbcGains
//   s2:   Section 4.3.1 Scenario 2: (500 m, 100 m, -pi); same gains as s1
// The robot starts at rest; the reference is Eq. 53.
#pragma once

#include <optional>
#include <string>

#include "firmware/control/tracking_controller.hpp"
#include "sim/wmr_model.hpp"

namespace wmr::sim {

struct Scenario {
  std::string name;
  Vec3 initial_pose = Vec3::Zero();  // [x0_m, y0_m, phi_rad]
  double default_tf_s = 140.0;
};

// nullopt for an unknown name.
[[nodiscard]] std::optional<Scenario> find_scenario(const std::string& name);

// Controller configuration for a scenario: kind, gains (fig3 or comparison) and nu (SOFBC, Eq. 17).
// The geometry is the controller's nominal one (Table I), independent of any plant mismatch.
[[nodiscard]] control::ControllerConfig scenario_controller(const Scenario& s, control::ControllerKind kind, double nu);

}  // namespace wmr::sim
