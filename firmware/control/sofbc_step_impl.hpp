// The SOFBC step (Eqs. 12-20) as inline code, shared by sofbc_step() (sofbc.cpp) and
// TrackingController::step(), which inlines it so that the step's signals go straight into its output
// and no call, temporary or copy stands between them. Include from .cpp files of firmware/control only.
#pragma once

#include <cmath>

#include "firmware/control/sofbc.hpp"

namespace wmr::control::detail {

// The step for one realisation of s(.): PreparedSaturation (any M, k) or UnitSaturation (M = k = 1).
template <typename Prepared, typename Sat>  // BasicSofbcPrepared<G>
[[gnu::always_inline]] inline StepStatus sofbc_step_with(const Prepared& config, const Sat& sat, SofbcState& state,
                                                         const Measurement& meas, const ReferenceSample& ref,
                                                         double dt_s, SofbcOutput& out) {
  const SofbcGains& g = config.gains;

  const Vec2 z = meas.y_m - state.yhat_m;            // z := y - y_hat
  const Vec2 e = meas.y_m - ref.position_m;          // e := y - y_d
  const Vec2 e_obs = state.yhat_m - ref.position_m;  // y_hat - y_d = e - z
  const Vec2 s_z = sat.value(z);
  const Vec2 s_eobs = sat.value(e_obs);

  const Vec2 yhat_dot = state.yo_hat_dot_mps + config.lambda_plus_kd * s_z;  // Eq. 19
  const Vec2 yr_dot = ref.velocity_mps - g.lambda * s_eobs;                  // Eq. 12
  const Vec2 yr_ddot =                                                       // Remark 1
      ref.acceleration_mps2 - g.lambda * sat.derivative_from_value(s_eobs).cwiseProduct(yhat_dot - ref.velocity_mps);
  const Vec2 yo_dot = yhat_dot - g.lambda * s_z;                                        // Eq. 14
  const Vec2 r_sum = yhat_dot - ref.velocity_mps + g.lambda * s_eobs + g.lambda * s_z;  // Remark 3

  const Vec4 regressor = bound_regressor(yr_dot, yr_ddot);  // G (Eq. 16)
  const double rho_hat = regressor.dot(state.theta_hat);    // rho_hat = G theta_hat
  const Vec2 robust = rho_hat * sat.value((g.nu * rho_hat / g.eps_t) * r_sum);

  const Vec2 v = -g.k1.cwiseProduct(sat.value(yo_dot - yr_dot)) - g.k2.cwiseProduct(s_eobs) - g.k2.cwiseProduct(s_z) -
                 robust;                // Eq. 17, bracket
  double sin_phi = 0.0, cos_phi = 0.0;  // one sincos() (GCC does not always merge sin and cos here)
  sin_cos(meas.phi_rad, sin_phi, cos_phi);
  Vec2 u = input_matrix_inverse(config.b2_inverse, sin_phi, cos_phi) * v;  // Eq. 17, u_a = B2^{-1} (...)
  if (g.command_limit_V > 0.0) {  // optional direction-preserving limit (see SofbcGains::command_limit_V)
    const double peak = u.cwiseAbs().maxCoeff();
    if (peak > g.command_limit_V) {
      // The clamp only removes the last-bit rounding of the scaling, so |u_i| <= limit holds exactly.
      u = (u * (g.command_limit_V / peak)).cwiseMax(-g.command_limit_V).cwiseMin(g.command_limit_V);
    }
  }

  // Advance the observer (Eqs. 19-20) and the adaptive law (Eq. 18) by one period (forward Euler).
  ObserverRates rates;
  rates.yhat_dot_mps = yhat_dot;
  rates.yo_hat_ddot_mps2 = yr_ddot + config.kd_lambda * sat.derivative_from_value(s_z).cwiseProduct(s_z);  // Eq. 20
  rates.theta_hat_dot = theta_hat_rate(g.adaptive, state.theta_hat, regressor, r_sum);                     // Eq. 18
  return commit_step(state, rates, dt_s, StepSignals{u, e, z, yhat_dot, yr_dot, r_sum, rho_hat}, out);
}

template <typename Prepared>  // BasicSofbcPrepared<G>
[[gnu::always_inline]] inline StepStatus sofbc_step_inline(const Prepared& config, SofbcState& state,
                                                           const Measurement& meas, const ReferenceSample& ref,
                                                           double dt_s, SofbcOutput& out) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return StepStatus::kBadDt;
  if (!all_finite_2(meas.y_m, ref.position_m, ref.velocity_mps, ref.acceleration_mps2) ||
      !std::isfinite(meas.phi_rad)) {
    return StepStatus::kNonFiniteInput;
  }
  return config.sat.unit() ? sofbc_step_with(config, UnitSaturation{}, state, meas, ref, dt_s, out)
                           : sofbc_step_with(config, config.sat, state, meas, ref, dt_s, out);
}

}  // namespace wmr::control::detail
