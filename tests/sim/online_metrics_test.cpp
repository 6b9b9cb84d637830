// Online metrics and the streamed log: the same values and bytes as the row-keeping path.
#include "sim/online_metrics.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "sim/scenario.hpp"

namespace wmr::sim {
namespace {

struct Rig {
  Scenario s = *find_scenario("s1");
  Plant plant{PlantParams{}, PlantOptions{}, s.initial_pose};
  control::TrackingController c{scenario_controller(s, control::ControllerKind::kSofbc, 1.0)};
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void expect_same(const Metrics& a, const Metrics& b) {
  EXPECT_EQ(format_metrics_json(a), format_metrics_json(b));  // %.17g: bit for bit
}

TEST(OnlineMetrics, StreamingEqualsRowsAndLogBytes) {
  ClosedLoopOptions o;
  o.tf_s = 12.34;
  Rig a;
  const ClosedLoopResult kept = run_closed_loop(a.plant, a.c, o);
  Rig b;
  MetricsAccumulator acc(o.control_dt_s, b.plant.params().u_max_V);
  const std::string path = ::testing::TempDir() + "/online_metrics_log.csv";
  CsvLogWriter w;
  ASSERT_TRUE(w.open(path));
  const std::size_t failed = run_closed_loop_streaming(b.plant, b.c, o, acc, &w);
  ASSERT_TRUE(w.close());
  EXPECT_EQ(failed, kept.failed_steps);
  EXPECT_EQ(acc.count(), kept.rows.size());
  expect_same(acc.finish(), kept.metrics);
  expect_same(acc.finish(), compute_metrics(kept.rows, o.control_dt_s, 24.0));
  EXPECT_EQ(slurp(path), format_log_csv(kept.rows));
  std::remove(path.c_str());
}

TEST(OnlineMetrics, FinalWindowWithShortAndEmptyRuns) {
  // Shorter than the 5 s window: every row is in it; empty: all zero.
  std::vector<LogRow> rows(3);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    rows[i].t_s = 0.02 * static_cast<double>(i);
    rows[i].e_m = Vec2(0.1 * static_cast<double>(3 - i), -0.5);
  }
  const Metrics m = compute_metrics(rows, 0.02, 24.0);
  EXPECT_EQ(m.e_final, Vec2(0.30000000000000004, 0.5));
  MetricsAccumulator empty(0.02, 24.0);
  expect_same(empty.finish(), Metrics{});
}

TEST(OnlineMetrics, ConvergenceTimeAndFlags) {
  MetricsAccumulator acc(1.0, 24.0, 5.0, 0.1);
  const double errs[] = {1.0, 0.05, 0.5, 0.05, 0.02, 0.01};
  for (std::size_t k = 0; k < 6; ++k) {
    LogRow r;
    r.t_s = static_cast<double>(k);
    r.e_m = Vec2(errs[k], 0.0);
    acc.add(r);
  }
  RunExtras x = acc.extras();
  EXPECT_TRUE(x.converged);
  EXPECT_EQ(x.convergence_time_s, 3.0);  // within 0.1 m from t = 3 on (t = 1 did not last)
  EXPECT_FALSE(x.non_finite);
  EXPECT_EQ(x.max_error_norm_m, 1.0);
  LogRow bad;
  bad.t_s = 6.0;
  bad.e_m = Vec2(std::nan(""), 0.0);
  acc.add(bad);
  x = acc.extras();
  EXPECT_FALSE(x.converged);
  EXPECT_TRUE(x.non_finite);
  EXPECT_TRUE(std::isnan(x.max_error_norm_m));
}

TEST(OnlineMetrics, LogWriterFailsOnAnUnwritablePath) {
  CsvLogWriter w;
  EXPECT_FALSE(w.open("/nonexistent-dir/x/log.csv"));
  EXPECT_FALSE(w.close());
}

TEST(OnlineMetrics, NeutralPerturbationChangesNothing) {
  ClosedLoopOptions o;
  o.tf_s = 6.0;
  Rig a;
  const ClosedLoopResult ref = run_closed_loop(a.plant, a.c, o);
  o.perturbation.pose_stale_cycles = 3;
  o.perturbation.loss_seed = 99;  // no loss rate, no delay, no command step: not active
  Rig b;
  EXPECT_EQ(format_log_csv(run_closed_loop(b.plant, b.c, o).rows), format_log_csv(ref.rows));
  o.perturbation.delay_cycles = 1;  // active: the first period has no pose yet (0 V), the rest lag by one
  Rig c;
  const ClosedLoopResult d = run_closed_loop(c.plant, c.c, o);
  EXPECT_EQ(d.rows[0].u_a_V, Vec2::Zero());
  EXPECT_EQ(d.rows[1].y_meas_m, ref.rows[0].y_meas_m);  // period 1 gets period 0's sample
  // period 2 gets period 1's: the same noise draw on the (now different) true output of period 1
  EXPECT_TRUE((d.rows[2].y_meas_m - d.rows[1].y_true_m).isApprox(ref.rows[1].y_meas_m - ref.rows[1].y_true_m, 1e-9));
}

}  // namespace
}  // namespace wmr::sim
