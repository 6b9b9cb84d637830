// The comparison controller of Section 4.3.1: the unsaturated output-feedback controller (OFBC) of
// Shojaei and Shahri [24], Eqs. 54-56, with the same adaptive bound (Eq. 18) as the SOFBC.
// Same interface and the same rules as sofbc.hpp: a pure step, state unchanged on error.
#pragma once

#include "firmware/control/adaptive_bound.hpp"
#include "firmware/control/lookahead_output.hpp"
#include "firmware/control/measurement.hpp"
#include "firmware/control/observer_state.hpp"
#include "firmware/control/reference.hpp"
#include "firmware/control/step_status.hpp"

namespace wmr::control {

struct OfbcGains {
  Vec2 k1 = Vec2::Constant(0.5);  // K1, Section 4.3.1 Scenario 1
  Vec2 k2 = Vec2::Constant(0.5);  // K2
  double lambda = 0.5;            // Lambda = lambda I (1/s)
  double kd = 10.0;               // observer gain k_d (1/s)
  double eps_t = 10.0;            // epsilon_t of the robust term
  AdaptiveBoundGains adaptive = AdaptiveBoundGains::paper_comparison();

  static OfbcGains paper_scenario1() { return OfbcGains{}; }
};

struct OfbcConfig {
  OfbcGains gains{};
  RobotGeometry geometry{};
};

// An OfbcConfig with the per-configuration constants computed once (see SofbcPrepared); bit-identical.
// G = OfbcGains: a copy of the gains (what TrackingController holds); G = const OfbcGains&: the caller's
// gains, not copied (ofbc_step(OfbcConfig), which prepares per call). The same constants either way.
template <typename G>
struct BasicOfbcPrepared {
  explicit BasicOfbcPrepared(const OfbcConfig& c)
      : gains(c.gains),
        b2_inverse(c.geometry),
        lambda_plus_kd(c.gains.lambda + c.gains.kd),
        kd_lambda(c.gains.kd * c.gains.lambda) {}
  G gains;
  InputMatrixCoeffs b2_inverse;
  double lambda_plus_kd;  // Lambda + k_d (Eq. 55), 1/s
  double kd_lambda;       // k_d Lambda (Eq. 56), 1/s^2
};
using OfbcPrepared = BasicOfbcPrepared<OfbcGains>;

using OfbcState = ObserverState;
using OfbcOutput = StepSignals;

[[nodiscard]] OfbcState ofbc_initial_state(const OfbcGains& gains, const Measurement& first);

[[nodiscard]] StepStatus ofbc_step(const OfbcConfig& config, OfbcState& state, const Measurement& meas,
                                   const ReferenceSample& ref, double dt_s, OfbcOutput& out);
[[nodiscard]] StepStatus ofbc_step(const OfbcPrepared& config, OfbcState& state, const Measurement& meas,
                                   const ReferenceSample& ref, double dt_s, OfbcOutput& out);

}  // namespace wmr::control
