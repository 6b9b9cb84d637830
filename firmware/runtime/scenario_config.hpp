// The controller configuration the firmware runs for a named scenario of the paper (Section 4): the
// firmware must not depend on sim/, so the mapping of sim/scenario.cpp (scenario_controller) is repeated
// here; tests/runtime/scenario_config_test.cpp checks the two agree.
//   fig3: SOFBC gains of Section 4.2 (SofbcGains::paper_fig3)
//   s1, s2: the comparison gains of Section 4.3.1 (SofbcGains::paper_comparison), OFBC of Scenario 1
// The reference is Eq. 53 with its default parameters.
#pragma once

#include <cstring>

#include "firmware/control/tracking_controller.hpp"

namespace wmr::runtime {

// False for an unknown scenario name.
[[nodiscard]] inline bool scenario_controller_config(const char* scenario, control::ControllerKind kind, double nu,
                                                     control::ControllerConfig& out) {
  const bool fig3 = std::strcmp(scenario, "fig3") == 0;
  if (!fig3 && std::strcmp(scenario, "s1") != 0 && std::strcmp(scenario, "s2") != 0) return false;
  control::ControllerConfig c;
  c.kind = kind;
  c.sofbc = fig3 ? control::SofbcGains::paper_fig3() : control::SofbcGains::paper_comparison();
  c.sofbc.nu = nu;
  c.ofbc = control::OfbcGains::paper_scenario1();
  c.geometry = control::RobotGeometry{};
  c.trajectory = control::Trajectory::paper();
  out = c;
  return true;
}

}  // namespace wmr::runtime
