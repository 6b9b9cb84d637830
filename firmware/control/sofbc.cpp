#include "firmware/control/sofbc.hpp"

#include "firmware/control/sofbc_step_impl.hpp"
#include "firmware/control/step_clones.hpp"

#include <cmath>

namespace wmr::control {

SofbcState sofbc_initial_state(const SofbcGains& gains, const Measurement& first) {
  SofbcState s;
  s.yhat_m = first.y_m;             // y_hat(0) = y(0)  =>  z(0) = 0
  s.yo_hat_dot_mps = Vec2::Zero();  // -(Lambda s(z(0)) + k_d s(z(0))) = 0, so y_hat'(0) = 0
  s.theta_hat = gains.adaptive.theta_hat_init;
  return s;
}

WMR_STEP_CLONES StepStatus sofbc_step(const SofbcConfig& config, SofbcState& state, const Measurement& meas,
                                      const ReferenceSample& ref, double dt_s, SofbcOutput& out) {
  return detail::sofbc_step_inline(BasicSofbcPrepared<const SofbcGains&>(config), state, meas, ref, dt_s, out);
}

WMR_STEP_CLONES StepStatus sofbc_step(const SofbcPrepared& config, SofbcState& state, const Measurement& meas,
                                      const ReferenceSample& ref, double dt_s, SofbcOutput& out) {
  return detail::sofbc_step_inline(config, state, meas, ref, dt_s, out);
}

Vec2 sofbc_command_bound_V(const SofbcConfig& config, double rho_hat, double phi_rad) {
  const SofbcGains& g = config.gains;
  const Vec2 v_max = g.sat.bound * (g.k1 + 2.0 * g.k2 + Vec2::Constant(std::abs(rho_hat)));
  const Vec2 bound = input_matrix_inverse(config.geometry, phi_rad).cwiseAbs() * v_max;
  return g.command_limit_V > 0.0 ? bound.cwiseMin(g.command_limit_V) : bound;
}

}  // namespace wmr::control
