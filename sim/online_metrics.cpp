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
  if (r.u_a_V.cwiseAbs().maxCoeff() > u_max_V_) ++saturated_;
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
