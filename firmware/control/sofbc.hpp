// The paper's saturated output-feedback tracking controller (SOFBC), Eqs. 12-20 with Remarks 1 and 3:
// a saturated velocity observer (Eqs. 19-20), the saturated control law (Eq. 17) and the adaptive bound
// with sigma-modification (Eq. 18), discretised with forward Euler at the loop period.
// Inputs are only the measured output y, the heading phi and the reference: no velocities, no masses,
// no motor constants. The step is a pure function of (config, state, measurement, reference, dt).
#pragma once

#include "firmware/control/adaptive_bound.hpp"
#include "firmware/control/lookahead_output.hpp"
#include "firmware/control/measurement.hpp"
#include "firmware/control/observer_state.hpp"
#include "firmware/control/reference.hpp"
#include "firmware/control/saturation.hpp"
#include "firmware/control/step_status.hpp"

namespace wmr::control {

struct SofbcGains {
  Vec2 k1 = Vec2::Constant(50.0);   // K1 (diagonal), V-equivalent units of the output-space command
  Vec2 k2 = Vec2::Constant(100.0);  // K2 (diagonal)
  double lambda = 2.2;              // Lambda = lambda I (1/s)
  double kd = 10.0;                 // observer gain k_d (1/s)
  double eps_t = 1.0;               // epsilon_t of the robust term (constant here)
  double nu = 1.0;                  // nu of Eq. 17 (not given in the paper)
  // 0: the paper's law. > 0: a provable limit on |u_a| per wheel (V). When B2^{-1} v of Eq. 17 would
  // exceed it on either wheel, the whole command is scaled by limit / max_i |u_i|: the output-space
  // direction v is kept (the driver's per-wheel clipping would bend it), only its size shrinks. Outside
  // the paper's analysis (it multiplies the bracket by a state-dependent factor in (0, 1]); measured with
  // wmr-sim: same tracking as the paper's law in Scenario 2 while never asking for more than 24 V.
  double command_limit_V = 0.0;
  Saturation sat{};  // s(.) = tanh(.) (Section 4.2)
  AdaptiveBoundGains adaptive{};

  // Section 4.2 (Fig. 3) defaults.
  static SofbcGains paper_fig3() { return SofbcGains{}; }
  // Section 4.3.1 comparison scenarios: the same gains, the comparison's adaptive parameters, eps_t = 10.
  static SofbcGains paper_comparison() {
    SofbcGains g;
    g.eps_t = 10.0;
    g.adaptive = AdaptiveBoundGains::paper_comparison();
    return g;
  }
};

struct SofbcConfig {
  SofbcGains gains{};
  RobotGeometry geometry{};
};

// A SofbcConfig with what is constant per configuration computed once: s(.) with its 1/M (when exact),
// r/2 and r L / (2b) of B2^{-1}, Lambda + k_d and k_d Lambda. TrackingController holds one; the
// SofbcConfig overload of sofbc_step() forms the constants per call. Both give the same results, bit for bit.
// G = SofbcGains: a copy of the gains (what TrackingController holds); G = const SofbcGains&: the caller's
// gains, not copied (sofbc_step(SofbcConfig), which prepares per call). The same constants either way.
template <typename G>
struct BasicSofbcPrepared {
  explicit BasicSofbcPrepared(const SofbcConfig& c)
      : gains(c.gains),
        sat(c.gains.sat),
        b2_inverse(c.geometry),
        lambda_plus_kd(c.gains.lambda + c.gains.kd),
        kd_lambda(c.gains.kd * c.gains.lambda) {}
  G gains;
  PreparedSaturation sat;
  InputMatrixCoeffs b2_inverse;
  double lambda_plus_kd;  // Lambda + k_d (Eq. 19), 1/s
  double kd_lambda;       // k_d Lambda (Eq. 20), 1/s^2
};
using SofbcPrepared = BasicSofbcPrepared<SofbcGains>;

using SofbcState = ObserverState;
using SofbcOutput = StepSignals;

// Initial conditions of Section 3.1: y_hat(0) = y(0), z(0) = 0, y_hat'(0) = 0 (hence the auxiliary
// observer state starts at -(Lambda + k_d) s(z(0)) = 0), theta_hat(0) from the gains.
[[nodiscard]] SofbcState sofbc_initial_state(const SofbcGains& gains, const Measurement& first);

// One control period: computes u_a at t_k from the state at t_k, then advances the state to t_k + dt.
// On any status but kOk, `state` and `out` are left unchanged.
[[nodiscard]] StepStatus sofbc_step(const SofbcConfig& config, SofbcState& state, const Measurement& meas,
                                    const ReferenceSample& ref, double dt_s, SofbcOutput& out);
// The same step with the constants already prepared (what the 50 Hz loop calls).
[[nodiscard]] StepStatus sofbc_step(const SofbcPrepared& config, SofbcState& state, const Measurement& meas,
                                    const ReferenceSample& ref, double dt_s, SofbcOutput& out);

// Analytic bound on |u_a| per wheel for a given rho_hat and heading: every saturated term of Eq. 17 is
// bounded by M, so |v_j| <= M (K1_j + 2 K2_j + |rho_hat|) and |u_i| <= sum_j |B2^{-1}_ij| |v_j|max
// (and never above command_limit_V when that is set).
[[nodiscard]] Vec2 sofbc_command_bound_V(const SofbcConfig& config, double rho_hat, double phi_rad);

}  // namespace wmr::control
