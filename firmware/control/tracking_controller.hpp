// TrackingController: what the runtime and the simulator hold. Selects SOFBC or OFBC, owns the
// reference trajectory and the controller state, and initialises the observer from the first
// measurement (Section 3.1). Time is an input: t_s is the trajectory time of this sample.
#pragma once

#include <cstdint>

#include "firmware/control/ofbc.hpp"
#include "firmware/control/sofbc.hpp"
#include "firmware/control/trajectory.hpp"

namespace wmr::control {

enum class ControllerKind : std::uint8_t { kSofbc = 0, kOfbc = 1 };

// What the firmware forgets when the controller resumes after a control gap (cycles without a usable pose
// or without permission to drive; [supervisor] controller_reset, configs/README.md):
//   kFull      the whole state: the observer (Section 3.1's initial conditions: y_hat = y, z = 0,
//              y_hat' = 0) and the adaptive estimate theta_hat (back to theta_hat(0), Eq. 18)
//   kObserver  the observer only, from the next measurement as in Section 3.1; theta_hat keeps what Eq. 18
//              has learnt (it estimates the uncertainty bound, a property of the robot, not of the gap)
//   kNone      nothing: the observer and theta_hat continue from where the gap left them
enum class ControllerReset : std::uint8_t { kFull = 0, kObserver = 1, kNone = 2 };

struct ControllerConfig {
  ControllerKind kind = ControllerKind::kSofbc;
  SofbcGains sofbc = SofbcGains::paper_fig3();
  OfbcGains ofbc = OfbcGains::paper_scenario1();
  RobotGeometry geometry{};
  Trajectory trajectory{};
};

// Everything one step produced (superset of both controllers' outputs), for logs and telemetry.
struct ControlOutput {
  Vec2 u_V = Vec2::Zero();     // commanded wheel voltages [right, left], unsaturated
  Vec2 yd_m = Vec2::Zero();    // y_d(t)
  Vec2 e_m = Vec2::Zero();     // y - y_d
  Vec2 yhat_m = Vec2::Zero();  // observer estimate at t (before the update)
  Vec2 yhat_dot_mps = Vec2::Zero();
  Vec2 r_sum_mps = Vec2::Zero();
  Vec4 theta_hat = Vec4::Zero();  // at t (before the update)
  double rho_hat = 0.0;
};

class TrackingController {
 public:
  explicit TrackingController(const ControllerConfig& config)
      : config_(config),
        sofbc_(SofbcConfig{config.sofbc, config.geometry}),
        ofbc_(OfbcConfig{config.ofbc, config.geometry}) {}

  // Forget the state; the next step re-initialises the observer from its measurement.
  void reset() {
    initialised_ = false;
    keep_theta_ = false;
  }
  // The reset of a control gap: kFull = reset(); kObserver: the next step re-initialises the observer from
  // its measurement and keeps theta_hat (when a step has set it); kNone: nothing.
  void reset(ControllerReset what) {
    if (what == ControllerReset::kFull) {
      reset();
    } else if (what == ControllerReset::kObserver) {
      keep_theta_ = keep_theta_ || initialised_;
      initialised_ = false;
    }
  }

  // One control period at trajectory time t_s with period dt_s. On error nothing changes.
  [[nodiscard]] StepStatus step(double t_s, double dt_s, const Measurement& meas, ControlOutput& out);

  [[nodiscard]] const ControllerConfig& config() const { return config_; }
  [[nodiscard]] bool initialised() const { return initialised_; }

 private:
  ControllerConfig config_;
  SofbcPrepared sofbc_;  // config_.sofbc and config_.geometry with the per-configuration constants formed once
  OfbcPrepared ofbc_;
  ObserverState state_{};  // the selected controller's state (both share its shape)
  bool initialised_ = false;
  bool keep_theta_ = false;  // the next initialisation keeps state_.theta_hat (reset(kObserver))
};

}  // namespace wmr::control
