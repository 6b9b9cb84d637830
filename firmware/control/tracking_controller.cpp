#include "firmware/control/tracking_controller.hpp"

#include <cmath>

#include "firmware/control/ofbc_step_impl.hpp"
#include "firmware/control/sofbc_step_impl.hpp"
#include "firmware/control/step_clones.hpp"

namespace wmr::control {

WMR_STEP_CLONES StepStatus TrackingController::step(double t_s, double dt_s, const Measurement& meas,
                                                    ControlOutput& out) {
  // t, y and phi finite (isfinite(t_s) && meas.finite()), in one packed test.
  if (!all_finite_2(meas.y_m, Vec2{t_s, meas.phi_rad})) return StepStatus::kNonFiniteInput;
  const ReferenceSample ref = config_.trajectory.sample(t_s);

  const bool sofbc = config_.kind == ControllerKind::kSofbc;
  if (!initialised_) {
    const Vec4 theta_kept = state_.theta_hat;
    state_ = sofbc ? sofbc_initial_state(config_.sofbc, meas) : ofbc_initial_state(config_.ofbc, meas);
    if (keep_theta_) state_.theta_hat = theta_kept;
  }
  // The output reports the state at t (before the update); the step leaves state_ unchanged on error.
  const Vec2 yhat_m = state_.yhat_m;
  const Vec4 theta_hat = state_.theta_hat;
  StepSignals sig;
  const StepStatus st = sofbc ? detail::sofbc_step_inline(sofbc_, state_, meas, ref, dt_s, sig)
                              : detail::ofbc_step_inline(ofbc_, state_, meas, ref, dt_s, sig);
  if (st != StepStatus::kOk) return st;
  out.u_V = sig.u_V;
  out.e_m = sig.e_m;
  out.yhat_m = yhat_m;
  out.yhat_dot_mps = sig.yhat_dot_mps;
  out.r_sum_mps = sig.r_sum_mps;
  out.theta_hat = theta_hat;
  out.rho_hat = sig.rho_hat;
  out.yd_m = ref.position_m;
  initialised_ = true;
  return StepStatus::kOk;
}

}  // namespace wmr::control
