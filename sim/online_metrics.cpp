#include "sim/online_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wmr::sim {

namespace {

// Component-wise max that propagates NaN (a NaN sample makes the maximum NaN instead of being skipped).
Vec2 max_propagating_nan(const Vec2& a, const Vec2& b) {
  Vec2 r = Vec2::Zero();
  for (int i = 0; i < 2; ++i) {
    r(i) = (std::isnan(a(i)) || std::isnan(b(i))) ? std::numeric_limits<double>::quiet_NaN() : std::max(a(i), b(i));
  }
  return r;
}

}  // namespace

void MetricsAccumulator::add(const LogRow& r) {
  ++n_;
  se_ += r.e_m.cwiseAbs2();
  su_ += r.u_a_V.cwiseAbs2();
  sus_ += r.u_as_V.cwiseAbs2();
  const Vec2 abs_e = r.e_m.cwiseAbs();
  e_max_ = max_propagating_nan(e_max_, abs_e);
  u_peak_ = max_propagating_nan(u_peak_, r.u_a_V.cwiseAbs());
  // Saturated: beyond the drivers' limit, or clipped at the SOFBC's command limit (scaled to it).
  const double u_abs_max = r.u_a_V.cwiseAbs().maxCoeff();
  constexpr double kClipRelTol = 1e-9;
  if (u_abs_max > u_max_V_ || (command_limit_V_ > 0.0 && u_abs_max >= command_limit_V_ * (1.0 - kClipRelTol))) {
    ++saturated_;
  }
  // Final window: T_f is at least n dt from now on; rows before n dt - window can never qualify.
  tail_.push_back(Tail{r.t_s, abs_e});
  const double tf_now = static_cast<double>(n_) * dt_s_;
  while (!tail_.empty() && !(tail_.front().t_s >= tf_now - window_s_ - 1e-9)) tail_.pop_front();

  // Extras.
  const bool finite = r.e_m.allFinite() && r.u_a_V.allFinite() && r.u_as_V.allFinite();
  if (!finite) non_finite_ = true;
  const double en = std::max(abs_e(0), abs_e(1));
  if (std::isnan(abs_e(0)) || std::isnan(abs_e(1)) || std::isnan(max_err_)) {
    max_err_ = std::numeric_limits<double>::quiet_NaN();
  } else {
    max_err_ = std::max(max_err_, en);
  }
  // Bad gains (BadGainRules).
  const double est = std::max(r.theta_hat.cwiseAbs().maxCoeff(), std::fabs(r.rho_hat));
  const double en_nan = std::isnan(abs_e(0)) || std::isnan(abs_e(1)) ? std::numeric_limits<double>::quiet_NaN() : en;
  if (!settled_ && r.t_s >= rules_.settle_s - 1e-9) {
    settled_ = true;
    err_at_settle_ = en_nan;
    err_after_settle_ = en_nan;
    est_at_settle_ = est;
  } else if (settled_) {
    err_after_settle_ = std::isnan(en_nan) || std::isnan(err_after_settle_) ? std::numeric_limits<double>::quiet_NaN()
                                                                            : std::max(err_after_settle_, en_nan);
  }
  est_last_ = est;
  est_max_ =
      std::isnan(est) || std::isnan(est_max_) ? std::numeric_limits<double>::quiet_NaN() : std::max(est_max_, est);
  const double limit_V = command_limit_V_ > 0.0 ? command_limit_V_ : u_max_V_;
  for (int j = 0; j < 2; ++j) {
    const double a = u_prev_(j);
    const double b = r.u_a_V(j);
    const double near = rules_.near_limit * limit_V;
    if (have_prev_ && std::fabs(a) >= near && std::fabs(b) >= near && a * b < 0.0) sign_changes_[j] += 1.0;
  }
  u_prev_ = r.u_a_V;
  have_prev_ = true;
  // Drift over the samples the controller ran on (its observer estimate set): before the first pose (a
  // CiA 402 start-up) the logged measurement is a placeholder.
  if (odometry_ && !(r.yhat_m(0) == 0.0 && r.yhat_m(1) == 0.0)) {
    const double d = (r.y_meas_m - r.y_true_m).norm();
    drift_max_ =
        std::isnan(d) || std::isnan(drift_max_) ? std::numeric_limits<double>::quiet_NaN() : std::max(drift_max_, d);
    drift_last_ = d;
  }
  const bool within = finite && abs_e(0) <= tol_m_ && abs_e(1) <= tol_m_;
  if (within && !last_within_) first_within_t_s_ = r.t_s;
  last_within_ = within;
}

Metrics MetricsAccumulator::finish() const {
  Metrics m;  // all zero: the metrics of an empty run
  if (n_ == 0) return m;
  const double tf = static_cast<double>(n_) * dt_s_;
  m.e_max = e_max_;
  m.u_peak = u_peak_;
  for (const Tail& t : tail_) {
    if (t.t_s >= tf - window_s_ - 1e-9) m.e_final = max_propagating_nan(m.e_final, t.abs_e);
  }
  // Eq. 57/58 with the rectangle rule over the dt samples, and Table III's convention (no dt).
  m.rms_e = (se_ * (dt_s_ / tf)).cwiseSqrt();
  m.rms_u = (su_ * (dt_s_ / tf)).cwiseSqrt();
  m.rms_u_sat = (sus_ * (dt_s_ / tf)).cwiseSqrt();
  m.rms_e_table3 = (se_ / tf).cwiseSqrt();
  m.rms_u_table3 = (su_ / tf).cwiseSqrt();
  m.rms_u_sat_table3 = (sus_ / tf).cwiseSqrt();
  m.saturated_fraction = static_cast<double>(saturated_) / static_cast<double>(n_);
  m.t_final = tf;
  // Bad gains (BadGainRules).
  m.error_at_settle_m = err_at_settle_;
  m.error_max_after_settle_m = err_after_settle_;
  m.divergence_bound_m = rules_.growth * err_at_settle_ + rules_.margin_m;
  m.diverged = non_finite_ || (settled_ && !(err_after_settle_ <= m.divergence_bound_m));
  m.chatter_sign_changes_per_s = std::max(sign_changes_[0], sign_changes_[1]) / tf;
  m.chatter_at_limit = m.chatter_sign_changes_per_s > rules_.chatter_per_s;
  m.estimate_at_settle = est_at_settle_;
  m.estimate_final = est_last_;
  m.estimate_runaway = !std::isfinite(est_last_) || !(est_max_ <= rules_.runaway_abs) ||
                       (settled_ && est_last_ > rules_.runaway_factor * std::max(1.0, est_at_settle_));
  m.has_odometry = odometry_;
  m.odometry_drift_max_m = drift_max_;
  m.odometry_drift_final_m = drift_last_;
  return m;
}

RunExtras MetricsAccumulator::extras() const {
  RunExtras x;
  x.converged = n_ > 0 && last_within_;
  x.convergence_time_s = x.converged ? first_within_t_s_ : 0.0;
  x.non_finite = non_finite_;
  x.max_error_norm_m = max_err_;
  return x;
}

}  // namespace wmr::sim
