// Online accumulation of the Table III metrics (sim/closed_loop.hpp Metrics): one add() per logged row,
// O(1) memory (plus the rows of the final window for e_f, ~250 at 50 Hz), and finish() gives exactly the
// values compute_metrics() gives for the same rows: the same sums and maxima in the same order, so
// metrics.json is bit-identical whether a run keeps its rows (tests, hil_log) or streams them (wmr-sim,
// wmr-campaign). compute_metrics() itself is implemented with this class.
//
// e_f needs T_f = rows * dt, which is known only at the end: the rows whose time could still lie in the
// final window are kept in a ring (a row with t_s < n dt - window - 1e-9 can never qualify again, n only
// grows) and the maximum is taken over them in row order in finish().
//
// Campaign extras (not in metrics.json): convergence time (the time of the first sample after which
// max_j |e_j| stays <= convergence_tol_m until the end), whether any sample was non-finite, the largest
// |e| seen (for a divergence flag).
#pragma once

#include <cstddef>
#include <deque>

#include "sim/closed_loop.hpp"

namespace wmr::sim {

struct RunExtras {
  bool converged = false;           // the last sample is within the tolerance
  double convergence_time_s = 0.0;  // first t after which |e| <= tol holds to the end (valid when converged)
  bool non_finite = false;          // a NaN/Inf error or command was seen
  double max_error_norm_m = 0.0;    // max_k max_j |e_j,k| (NaN-propagating)
};

// Bad gains, from the same rows (metrics.json fields; wmr-sim exits kExitDiverged when diverged):
//  - diverged: after settle_s, max_j |e_j| rose above growth * (its value at settle_s) + margin_m, or any
//    error / command was non-finite. A converging run only shrinks after settle_s; a diverging one grows.
//  - chatter_at_limit: u_a of a wheel changed sign between two consecutive samples that were both within
//    near_limit of the limit (command_limit_V when set, else u_max), more than chatter_per_s times per second.
//  - estimate_runaway: max(|theta_hat|_inf, |rho_hat|) at the end is more than runaway_factor times its
//    value at settle_s (at least 1), or ever above runaway_abs, or non-finite: the adaptive law (Eqs. 17-18)
//    is still climbing or has run off.
//  - saturated_fraction counts the samples with |u_a| > u_max AND those clipped at command_limit_V.
struct BadGainRules {
  double settle_s = 20.0;
  double growth = 2.0;
  double margin_m = 1.0;
  double near_limit = 0.9;  // share of the limit
  double chatter_per_s = 2.0;
  double runaway_factor = 10.0;
  double runaway_abs = 1e6;
};

class MetricsAccumulator {
 public:
  MetricsAccumulator(double dt_s, double u_max_V, double final_window_s = 5.0, double convergence_tol_m = 0.05)
      : dt_s_(dt_s), u_max_V_(u_max_V), window_s_(final_window_s), tol_m_(convergence_tol_m) {}

  void add(const LogRow& r);
  // The SOFBC's command limit (SofbcGains::command_limit_V; 0: none): samples clipped at it count as saturated.
  void set_command_limit(double command_limit_V) { command_limit_V_ = command_limit_V; }
  // Pose source odometry: report the drift |y_meas - y_true| (metrics.json odometry_drift_*).
  void set_odometry(bool on) { odometry_ = on; }
  void set_rules(const BadGainRules& r) { rules_ = r; }

  [[nodiscard]] Metrics finish() const;
  [[nodiscard]] RunExtras extras() const;
  [[nodiscard]] std::size_t count() const { return n_; }

 private:
  struct Tail {
    double t_s = 0.0;
    Vec2 abs_e = Vec2::Zero();
  };
  double dt_s_;
  double u_max_V_;
  double window_s_;
  double tol_m_;
  std::size_t n_ = 0;
  Vec2 se_ = Vec2::Zero();
  Vec2 su_ = Vec2::Zero();
  Vec2 sus_ = Vec2::Zero();
  Vec2 e_max_ = Vec2::Zero();
  Vec2 u_peak_ = Vec2::Zero();
  std::size_t saturated_ = 0;
  std::deque<Tail> tail_;
  // Extras.
  bool non_finite_ = false;
  bool last_within_ = false;
  double first_within_t_s_ = 0.0;  // start of the current run of samples within tol
  double max_err_ = 0.0;
  // Bad gains and drift.
  double command_limit_V_ = 0.0;
  bool odometry_ = false;
  BadGainRules rules_{};
  bool settled_ = false;
  double err_at_settle_ = 0.0;
  double err_after_settle_ = 0.0;
  double est_at_settle_ = 0.0;
  double est_last_ = 0.0;
  double est_max_ = 0.0;
  Vec2 u_prev_ = Vec2::Zero();
  bool have_prev_ = false;
  double sign_changes_[2] = {0.0, 0.0};
  double drift_max_ = 0.0;
  double drift_last_ = 0.0;
};

}  // namespace wmr::sim
