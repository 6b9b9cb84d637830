// State and per-step signals shared by the two output-feedback controllers (SOFBC and OFBC): both run
// a velocity observer (Eqs. 19-20, resp. 55-56) and the adaptive bound of Eq. 18, integrated with
// forward Euler at the loop period. One step either commits completely or leaves the state unchanged.
#pragma once

#include <cmath>

#include "firmware/control/step_status.hpp"
#include "firmware/control/types.hpp"

namespace wmr::control {

struct ObserverState {
  Vec2 yhat_m = Vec2::Zero();          // y_hat, the observer's output estimate
  Vec2 yo_hat_dot_mps = Vec2::Zero();  // auxiliary observer state (written y_hat_o' in Eqs. 19-20, 55-56)
  Vec4 theta_hat = Vec4::Zero();       // adaptive bound parameters (Eq. 18)
};

// What one step produced besides the command: the internal signals a log or a plot wants.
struct StepSignals {
  Vec2 u_V = Vec2::Zero();           // commanded wheel voltages [right, left], before driver saturation
  Vec2 e_m = Vec2::Zero();           // e = y - y_d
  Vec2 z_m = Vec2::Zero();           // z = y - y_hat
  Vec2 yhat_dot_mps = Vec2::Zero();  // observer velocity estimate
  Vec2 yr_dot_mps = Vec2::Zero();    // reference velocity y_r' (Eq. 12)
  Vec2 r_sum_mps = Vec2::Zero();     // r1_hat + r2_hat (Remark 3)
  double rho_hat = 0.0;              // rho_hat = G theta_hat
};

// Time derivatives of the observer/adaptation state at t_k.
struct ObserverRates {
  Vec2 yhat_dot_mps = Vec2::Zero();
  Vec2 yo_hat_ddot_mps2 = Vec2::Zero();
  Vec4 theta_hat_dot = Vec4::Zero();
};

// Advance the state by one forward-Euler period and publish the signals, but only if everything is
// finite; otherwise return kNonFiniteOutput and touch nothing.
[[nodiscard]] [[gnu::always_inline]] inline StepStatus commit_step(ObserverState& state, const ObserverRates& rates,
                                                                   double dt_s, const StepSignals& signals,
                                                                   StepSignals& out) {
  ObserverState next;
  next.yhat_m = state.yhat_m + dt_s * rates.yhat_dot_mps;
  next.yo_hat_dot_mps = state.yo_hat_dot_mps + dt_s * rates.yo_hat_ddot_mps2;
  next.theta_hat = state.theta_hat + dt_s * rates.theta_hat_dot;
  if (!all_finite_2(signals.u_V, next.yhat_m, next.yo_hat_dot_mps, next.theta_hat.head<2>(),
                    next.theta_hat.tail<2>()) ||
      !std::isfinite(signals.rho_hat)) {
    return StepStatus::kNonFiniteOutput;
  }
  state = next;
  out = signals;
  return StepStatus::kOk;
}

}  // namespace wmr::control
