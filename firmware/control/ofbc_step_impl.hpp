// The OFBC step (Eqs. 54-56) as inline code, shared by ofbc_step() (ofbc.cpp) and
// TrackingController::step() (see sofbc_step_impl.hpp). Include from .cpp files of firmware/control only.
#pragma once

#include <cmath>

#include "firmware/control/ofbc.hpp"

namespace wmr::control::detail {

template <typename Prepared>  // BasicOfbcPrepared<G>
[[gnu::always_inline]] inline StepStatus ofbc_step_inline(const Prepared& config, OfbcState& state,
                                                          const Measurement& meas, const ReferenceSample& ref,
                                                          double dt_s, OfbcOutput& out) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return StepStatus::kBadDt;
  if (!all_finite_2(meas.y_m, ref.position_m, ref.velocity_mps, ref.acceleration_mps2) ||
      !std::isfinite(meas.phi_rad)) {
    return StepStatus::kNonFiniteInput;
  }
  const OfbcGains& g = config.gains;

  const Vec2 z = meas.y_m - state.yhat_m;            // z := y - y_hat
  const Vec2 e = meas.y_m - ref.position_m;          // e := y - y_d
  const Vec2 e_obs = state.yhat_m - ref.position_m;  // y_hat - y_d

  const Vec2 yhat_dot = state.yo_hat_dot_mps + config.lambda_plus_kd * z;  // Eq. 55
  const Vec2 yr_dot = ref.velocity_mps - g.lambda * e_obs;                 // Eq. 12 unsaturated
  const Vec2 yr_ddot = ref.acceleration_mps2 - g.lambda * (yhat_dot - ref.velocity_mps);
  const Vec2 yo_dot = yhat_dot - g.lambda * z;                                       // Eq. 14 unsaturated
  const Vec2 r_sum = yhat_dot - ref.velocity_mps + g.lambda * e_obs + g.lambda * z;  // Remark 3

  const Vec4 regressor = bound_regressor(yr_dot, yr_ddot);
  const double rho_hat = regressor.dot(state.theta_hat);
  // Robust term of Eq. 54: (r1+r2) rho^2 / (rho ||r1+r2|| + eps_t).
  const double r_sum_norm = r_sum.norm();
  const Vec2 robust = r_sum * (rho_hat * rho_hat / (rho_hat * r_sum_norm + g.eps_t));

  const Vec2 v = -g.k1.cwiseProduct(yo_dot - yr_dot) - g.k2.cwiseProduct(e + z) - robust;  // Eq. 54
  const Vec2 u = input_matrix_inverse(config.b2_inverse, meas.phi_rad) * v;

  ObserverRates rates;
  rates.yhat_dot_mps = yhat_dot;
  rates.yo_hat_ddot_mps2 = yr_ddot + config.kd_lambda * z;                                             // Eq. 56
  rates.theta_hat_dot = theta_hat_rate_from_norm(g.adaptive, state.theta_hat, regressor, r_sum_norm);  // Eq. 18
  return commit_step(state, rates, dt_s, StepSignals{u, e, z, yhat_dot, yr_dot, r_sum, rho_hat}, out);
}

}  // namespace wmr::control::detail
