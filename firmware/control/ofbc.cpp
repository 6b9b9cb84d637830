#include "firmware/control/ofbc.hpp"

#include "firmware/control/ofbc_step_impl.hpp"
#include "firmware/control/step_clones.hpp"

#include <cmath>

namespace wmr::control {

OfbcState ofbc_initial_state(const OfbcGains& gains, const Measurement& first) {
  OfbcState s;
  s.yhat_m = first.y_m;  // y_hat(0) = y(0), y_hat'(0) = 0, as for the SOFBC (Section 3.1)
  s.theta_hat = gains.adaptive.theta_hat_init;
  return s;
}

WMR_STEP_CLONES StepStatus ofbc_step(const OfbcConfig& config, OfbcState& state, const Measurement& meas,
                                     const ReferenceSample& ref, double dt_s, OfbcOutput& out) {
  return detail::ofbc_step_inline(BasicOfbcPrepared<const OfbcGains&>(config), state, meas, ref, dt_s, out);
}

WMR_STEP_CLONES StepStatus ofbc_step(const OfbcPrepared& config, OfbcState& state, const Measurement& meas,
                                     const ReferenceSample& ref, double dt_s, OfbcOutput& out) {
  return detail::ofbc_step_inline(config, state, meas, ref, dt_s, out);
}

}  // namespace wmr::control
