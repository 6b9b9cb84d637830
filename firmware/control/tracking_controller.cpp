#include "firmware/control/tracking_controller.hpp"

#include <cmath>

namespace wmr::control {

StepStatus TrackingController::step(double t_s, double dt_s, const Measurement& meas, ControlOutput& out) {
  if (!std::isfinite(t_s)) return StepStatus::kNonFiniteInput;
  if (!meas.finite()) return StepStatus::kNonFiniteInput;
  const ReferenceSample ref = config_.trajectory.sample(t_s);

  if (config_.kind == ControllerKind::kSofbc) {
    SofbcState state = initialised_ ? sofbc_state_ : sofbc_initial_state(config_.sofbc, meas);
    const SofbcState before = state;
    SofbcOutput o;
    const StepStatus st = sofbc_step(SofbcConfig{config_.sofbc, config_.geometry}, state, meas, ref, dt_s, o);
    if (st != StepStatus::kOk) return st;
    sofbc_state_ = state;
    out.u_V = o.u_V;
    out.e_m = o.e_m;
    out.yhat_m = before.yhat_m;
    out.yhat_dot_mps = o.yhat_dot_mps;
    out.r_sum_mps = o.r_sum_mps;
    out.theta_hat = before.theta_hat;
    out.rho_hat = o.rho_hat;
  } else {
    OfbcState state = initialised_ ? ofbc_state_ : ofbc_initial_state(config_.ofbc, meas);
    const OfbcState before = state;
    OfbcOutput o;
    const StepStatus st = ofbc_step(OfbcConfig{config_.ofbc, config_.geometry}, state, meas, ref, dt_s, o);
    if (st != StepStatus::kOk) return st;
    ofbc_state_ = state;
    out.u_V = o.u_V;
    out.e_m = o.e_m;
    out.yhat_m = before.yhat_m;
    out.yhat_dot_mps = o.yhat_dot_mps;
    out.r_sum_mps = o.r_sum_mps;
    out.theta_hat = before.theta_hat;
    out.rho_hat = o.rho_hat;
  }
  out.yd_m = ref.position_m;
  initialised_ = true;
  return StepStatus::kOk;
}

}  // namespace wmr::control
