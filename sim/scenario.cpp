#include "sim/scenario.hpp"

#include <numbers>

namespace wmr::sim {

std::optional<Scenario> find_scenario(const std::string& name) {
  constexpr double pi = std::numbers::pi;
  if (name == "fig3") return Scenario{"fig3", Vec3{15.0, 12.0, -pi / 6.0}, 140.0};
  if (name == "s1") return Scenario{"s1", Vec3{50.0, 20.0, -pi}, 140.0};
  if (name == "s2") return Scenario{"s2", Vec3{500.0, 100.0, -pi}, 400.0};
  return std::nullopt;
}

control::ControllerConfig scenario_controller(const Scenario& s, control::ControllerKind kind, double nu) {
  control::ControllerConfig c;
  c.kind = kind;
  c.sofbc = s.name == "fig3" ? control::SofbcGains::paper_fig3() : control::SofbcGains::paper_comparison();
  c.sofbc.nu = nu;
  c.ofbc = control::OfbcGains::paper_scenario1();
  c.geometry = control::RobotGeometry{};
  c.trajectory = control::Trajectory::paper();
  return c;
}

}  // namespace wmr::sim
