// wmr_cross_sim_dump: one paper scenario through the plant emulator (sim/, the same closed loop as
// wmr-sim with its default configuration) with every logged signal written as a C99 hex float (%a),
// for a bit-level host-vs-target comparison (wmr-sim's own log.csv keeps 10 significant digits).
//   wmr_cross_sim_dump --scenario fig3|s1|s2 --controller sofbc|ofbc [--tf S] --out FILE
#include <cstdio>
#include <cstdlib>
#include <string>

#include "sim/closed_loop.hpp"
#include "sim/config.hpp"
#include "sim/scenario.hpp"

int main(int argc, char** argv) {
  using namespace wmr;
  std::string scenario_name = "s1";
  std::string controller = "sofbc";
  std::string out_path;
  double tf_s = -1.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--scenario") {
      scenario_name = argv[i + 1];
    } else if (a == "--controller") {
      controller = argv[i + 1];
    } else if (a == "--tf") {
      tf_s = std::strtod(argv[i + 1], nullptr);
    } else if (a == "--out") {
      out_path = argv[i + 1];
    } else {
      std::fprintf(stderr, "wmr_cross_sim_dump: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  const auto scenario = sim::find_scenario(scenario_name);
  if (!scenario || out_path.empty() || (controller != "sofbc" && controller != "ofbc")) {
    std::fprintf(stderr,
                 "usage: wmr_cross_sim_dump --scenario fig3|s1|s2 --controller sofbc|ofbc [--tf S] --out FILE\n");
    return 2;
  }
  const control::ControllerKind kind =
      controller == "sofbc" ? control::ControllerKind::kSofbc : control::ControllerKind::kOfbc;
  sim::SimConfig cfg;
  sim::ClosedLoopOptions loop;
  loop.tf_s = tf_s > 0.0 ? tf_s : scenario->default_tf_s;
  sim::Plant plant(cfg.plant_params(), cfg.options, scenario->initial_pose);
  control::TrackingController ctl(sim::scenario_controller(*scenario, kind, 1.0));
  const sim::ClosedLoopResult res = sim::run_closed_loop(plant, ctl, loop);

  std::FILE* f = std::fopen(out_path.c_str(), "w");
  if (f == nullptr) {
    std::perror(out_path.c_str());
    return 1;
  }
  std::fprintf(f,
               "t_s,x0_m,y0_m,phi_rad,v1_mps,v2_radps,y1_m,y2_m,phi_meas_rad,yd1_m,yd2_m,e1_m,e2_m,u_a1_V,u_a2_V,"
               "u_as1_V,u_as2_V,theta_hat1,theta_hat2,theta_hat3,theta_hat4,rho_hat,yhat1_m,yhat2_m,"
               "yhat_dot1_mps,yhat_dot2_mps,status\n");
  for (const sim::LogRow& r : res.rows) {
    const double v[] = {r.t_s,
                        r.q(0),
                        r.q(1),
                        r.q(2),
                        r.v(0),
                        r.v(1),
                        r.y_meas_m(0),
                        r.y_meas_m(1),
                        r.phi_meas_rad,
                        r.yd_m(0),
                        r.yd_m(1),
                        r.e_m(0),
                        r.e_m(1),
                        r.u_a_V(0),
                        r.u_a_V(1),
                        r.u_as_V(0),
                        r.u_as_V(1),
                        r.theta_hat(0),
                        r.theta_hat(1),
                        r.theta_hat(2),
                        r.theta_hat(3),
                        r.rho_hat,
                        r.yhat_m(0),
                        r.yhat_m(1),
                        r.yhat_dot_mps(0),
                        r.yhat_dot_mps(1)};
    for (double x : v) std::fprintf(f, "%a,", x);
    std::fprintf(f, "%d\n", static_cast<int>(r.status));
  }
  std::fclose(f);
  return res.failed_steps == 0 ? 0 : 3;
}
