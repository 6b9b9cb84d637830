// wmr_cross_closed_loop: the control core in a closed loop with the trivial kinematic plant
// (kinematic_loop.hpp), every signal written as a C99 hex float (%a), so two runs can be compared bit
// for bit. Built for the host and for the target; tests/cross compares the two logs.
//   wmr_cross_closed_loop --controller sofbc|ofbc [--cycles N] --out FILE
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware/control/tracking_controller.hpp"
#include "tests/cross/kinematic_loop.hpp"

int main(int argc, char** argv) {
  using namespace wmr;
  const char* controller = "sofbc";
  const char* out_path = nullptr;
  long cycles = 7000;  // 140 s at 50 Hz: Scenario 1's length
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--controller") == 0) {
      controller = argv[i + 1];
    } else if (std::strcmp(argv[i], "--cycles") == 0) {
      cycles = std::strtol(argv[i + 1], nullptr, 10);
    } else if (std::strcmp(argv[i], "--out") == 0) {
      out_path = argv[i + 1];
    } else {
      std::fprintf(stderr, "wmr_cross_closed_loop: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  control::ControllerConfig cfg;
  if (std::strcmp(controller, "sofbc") == 0) {
    cfg.kind = control::ControllerKind::kSofbc;
  } else if (std::strcmp(controller, "ofbc") == 0) {
    cfg.kind = control::ControllerKind::kOfbc;
  } else {
    std::fprintf(stderr, "wmr_cross_closed_loop: unknown controller %s\n", controller);
    return 2;
  }
  if (out_path == nullptr || cycles <= 0) {
    std::fprintf(stderr, "usage: wmr_cross_closed_loop --controller sofbc|ofbc [--cycles N] --out FILE\n");
    return 2;
  }
  std::FILE* f = std::fopen(out_path, "w");
  if (f == nullptr) {
    std::perror(out_path);
    return 1;
  }
  constexpr double kPeriod_s = 0.02;
  control::TrackingController ctl(cfg);
  cross::KinematicPlant plant({}, control::Vec3{4.0, 3.0, -0.6});
  std::fprintf(f,
               "k,x0_m,y0_m,phi_rad,u1_V,u2_V,e1_m,e2_m,yhat1_m,yhat2_m,yhat_dot1_mps,yhat_dot2_mps,"
               "theta_hat1,theta_hat2,theta_hat3,theta_hat4,rho_hat,status\n");
  int failed = 0;
  for (long k = 0; k < cycles; ++k) {
    control::ControlOutput o;
    const control::StepStatus st = ctl.step(static_cast<double>(k) * kPeriod_s, kPeriod_s, plant.measure(), o);
    if (st != control::StepStatus::kOk) {
      ++failed;
      o = control::ControlOutput{};
    }
    const control::Vec3& q = plant.pose();
    std::fprintf(f, "%ld,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%d\n", k, q(0), q(1), q(2), o.u_V(0), o.u_V(1),
                 o.e_m(0), o.e_m(1), o.yhat_m(0), o.yhat_m(1), o.yhat_dot_mps(0), o.yhat_dot_mps(1), o.theta_hat(0),
                 o.theta_hat(1), o.theta_hat(2), o.theta_hat(3), o.rho_hat, static_cast<int>(st));
    plant.advance(kPeriod_s, o.u_V);
  }
  std::fclose(f);
  return failed == 0 ? 0 : 3;
}
