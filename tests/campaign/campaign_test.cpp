// wmr-campaign core: distributions, draws, Wilson interval, percentiles, the pose-loss process.
#include "tools/campaign/campaign.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "firmware/control/tracking_controller.hpp"
#include "sim/closed_loop.hpp"
#include "sim/online_metrics.hpp"
#include "sim/rng.hpp"
#include "tools/campaign/quantile_sketch.hpp"

namespace wmr::campaign {
namespace {

TEST(CampaignDistribution, ParsesAndRejects) {
  Distribution d;
  EXPECT_EQ(parse_distribution("uniform(0.7, 1.3)", d), "");
  EXPECT_EQ(d.kind, DistKind::kUniform);
  EXPECT_EQ(d.min(), 0.7);
  EXPECT_EQ(d.max(), 1.3);
  EXPECT_EQ(parse_distribution(" normal(1, 0.1, 0.5, 1.5) ", d), "");
  EXPECT_EQ(d.kind, DistKind::kNormal);
  EXPECT_EQ(d.min(), 0.5);
  EXPECT_EQ(parse_distribution("2.5", d), "");
  EXPECT_EQ(d.kind, DistKind::kConstant);
  EXPECT_EQ(parse_distribution("constant(3)", d), "");
  EXPECT_EQ(d.a, 3.0);
  EXPECT_NE(parse_distribution("uniform(2, 1)", d).find("min > max"), std::string::npos);
  EXPECT_NE(parse_distribution("uniform(1)", d), "");
  EXPECT_NE(parse_distribution("uniform(1, inf)", d), "");
  EXPECT_NE(parse_distribution("normal(1, -1, 0, 2)", d), "");
  EXPECT_NE(parse_distribution("normal(3, 1, 0, 2)", d), "");  // mean outside the clip
  EXPECT_NE(parse_distribution("triangle(1, 2)", d).find("unknown distribution"), std::string::npos);
  EXPECT_NE(parse_distribution("1.5x", d), "");
  EXPECT_NE(parse_distribution("uniform(1, 2", d), "");
}

TEST(CampaignSeeds, DependOnlyOnSeedRunAndStream) {
  EXPECT_EQ(derive_seed(1, 2, 3), derive_seed(1, 2, 3));
  EXPECT_NE(derive_seed(1, 2, 3), derive_seed(1, 3, 3));
  EXPECT_NE(derive_seed(1, 2, 3), derive_seed(2, 2, 3));
  EXPECT_NE(derive_seed(1, 2, 3), derive_seed(1, 2, 4));
  EXPECT_NE(derive_seed(0, 0, 0), 0U);
}

CampaignSpec spec_from(const std::string& text) {
  const std::string path = ::testing::TempDir() + "/campaign_test_spec.ini";
  std::ofstream(path) << text;
  CampaignSpec s;
  const std::string err = load_campaign_spec(path, s);
  EXPECT_EQ(err, "");
  std::remove(path.c_str());
  return s;
}

TEST(CampaignDraws, InRangeDeterministicAndIndependentOfOtherKeys) {
  const CampaignSpec a = spec_from(
      "[campaign]\nruns = 10\ncontrollers = sofbc\n[perturb]\nmc_kg_factor = uniform(0.7, 1.3)\n"
      "ka1 = normal(1.92, 0.5, 1.5, 2.2)\ndelay_cycles = uniform(0, 2)\n");
  const CampaignSpec b = spec_from(
      "[campaign]\nruns = 10\ncontrollers = sofbc\n[perturb]\nnoise_sigma_m = uniform(0, 1)\n"
      "mc_kg_factor = uniform(0.7, 1.3)\n");
  int delays[3] = {0, 0, 0};
  for (std::uint64_t i = 0; i < 3000; ++i) {
    const RunDraws d = draw_run(a, i);
    ASSERT_EQ(d.values.size(), 3U);
    EXPECT_GE(d.values[0], 0.7);
    EXPECT_LT(d.values[0], 1.3);
    EXPECT_GE(d.values[1], 1.5);
    EXPECT_LE(d.values[1], 2.2);
    ASSERT_TRUE(d.values[2] == 0.0 || d.values[2] == 1.0 || d.values[2] == 2.0);
    ++delays[static_cast<int>(d.values[2])];
    EXPECT_EQ(d.values[0], draw_run(b, i).values[1]);  // the same key draws the same, whatever else the spec has
  }
  for (const int n : delays) EXPECT_NEAR(n, 1000, 120);  // 0, 1 and 2 equally likely
  EXPECT_NE(draw_run(a, 1).noise_seed, draw_run(a, 2).noise_seed);
}

TEST(CampaignStats, WilsonAndPercentile) {
  double lo = 0.0, hi = 0.0;
  wilson_interval(0, 0, lo, hi);
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 1.0);
  wilson_interval(50, 100, lo, hi);  // textbook: [0.4038, 0.5962]
  EXPECT_NEAR(lo, 0.40383, 1e-5);
  EXPECT_NEAR(hi, 0.59617, 1e-5);
  wilson_interval(100, 100, lo, hi);
  EXPECT_NEAR(lo, 0.96301, 1e-5);
  EXPECT_EQ(hi, 1.0);
  const std::vector<double> v = {1.0, 2.0, 3.0, 4.0, 5.0};
  EXPECT_EQ(percentile(v, 50.0), 3.0);
  EXPECT_DOUBLE_EQ(percentile(v, 5.0), 1.2);  // numpy.percentile(v, 5)
  EXPECT_EQ(percentile(v, 100.0), 5.0);
  EXPECT_EQ(percentile({}, 50.0), 0.0);
}

TEST(CampaignLoop, PoseLossRateAndBursts) {
  // The loss process alone: run the loop with a kinematic-free check of the held samples' ages.
  const sim::Scenario s = *sim::find_scenario("s1");
  sim::Plant plant(sim::PlantParams{}, sim::PlantOptions{}, s.initial_pose);
  control::TrackingController c(sim::scenario_controller(s, control::ControllerKind::kSofbc, 1.0));
  sim::ClosedLoopOptions o;
  o.tf_s = 200.0;
  o.perturbation.pose_loss_rate = 0.05;
  o.perturbation.pose_loss_burst_cycles = 2.0;
  o.perturbation.pose_stale_cycles = 1000000;  // never stale: every period steps, on the held sample if lost
  o.perturbation.loss_seed = 5;
  const sim::ClosedLoopResult r = sim::run_closed_loop(plant, c, o);
  std::size_t held = 0, bursts = 0;
  for (std::size_t k = 1; k < r.rows.size(); ++k) {
    const bool same = r.rows[k].y_meas_m == r.rows[k - 1].y_meas_m;
    held += same ? 1 : 0;
    if (same && (k < 2 || r.rows[k - 1].y_meas_m != r.rows[k - 2].y_meas_m)) ++bursts;
  }
  const double rate = static_cast<double>(held) / static_cast<double>(r.rows.size());
  EXPECT_NEAR(rate, 0.05, 0.01);
  EXPECT_NEAR(static_cast<double>(held) / static_cast<double>(bursts), 2.0, 0.3);
}

// runs.csv: a non-finite metric is an empty field; the merge reads it as "no value" (counted non_finite,
// left out of the percentiles), and the text "nan" or "inf" is a malformed file, not a guess.
TEST(CampaignRunsCsv, EmptyFieldIsANonFiniteMetricAndNanTextIsAnError) {
  Manifest m;
  m.controllers = {"sofbc"};
  m.runs = 2;
  m.selection = "all";
  const std::string head =
      "run,controller,e_final1_m,e_final2_m,rms_e1_table3_m,rms_e2_table3_m,u_peak_V,saturated_fraction,"
      "convergence_time_s,nan,diverged,never_converged,success\n";
  std::string err;
  const std::string s = summary_json(m,
                                     head +
                                         "0,sofbc,0.5,0.25,1,2,3,0,4,0,0,0,1\n"
                                         "1,sofbc,,,,,,,4,1,1,0,0\n",
                                     err);
  ASSERT_EQ(err, "");
  EXPECT_NE(s.find("\"nan\": 1"), std::string::npos) << s;  // the run flagged nan is counted
  const std::size_t ef = s.find("\"e_final_m\"");
  ASSERT_NE(ef, std::string::npos);
  const std::string e_final = s.substr(ef, s.find('}', ef) - ef);
  EXPECT_NE(e_final.find("\"n\": 1"), std::string::npos) << e_final;
  EXPECT_NE(e_final.find("\"non_finite\": 1"), std::string::npos) << e_final;
  EXPECT_NE(e_final.find("\"max\": 0.5"), std::string::npos) << e_final;
  EXPECT_EQ(s.find("nan,"), std::string::npos);
  for (const char* bad : {"nan", "-nan", "inf", "0.5x"}) {
    err.clear();
    (void)summary_json(m, head + "0,sofbc," + bad + ",0.25,1,2,3,0,4,0,0,0,1\n", err);
    EXPECT_EQ(err, "runs.csv:2: bad number") << bad;
  }
}

// Percentiles: exact (numpy's rule) up to kExactValues values, then a log-bucketed sketch within the
// relative accuracy of the exact percentile, in memory that does not grow with the count; merging two
// sketches equals one sketch fed both streams.
TEST(QuantileSketch, ExactWhileSmallThenBoundedAndAccurate) {
  QuantileSketch q;
  std::vector<double> v = {5.0, 1.0, 4.0, 2.0, 3.0};
  for (const double x : v) q.add(x);
  q.add(std::nan(""));
  std::sort(v.begin(), v.end());
  EXPECT_TRUE(q.exact());
  for (const double p : {5.0, 50.0, 95.0}) EXPECT_EQ(q.percentile(p), percentile(v, p)) << p;
  EXPECT_EQ(q.non_finite(), 1U);
  EXPECT_EQ(q.max(), 5.0);

  sim::Rng rng(7);
  QuantileSketch big, a, b;
  std::vector<double> all;
  std::size_t mem_at_1e4 = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = std::exp(rng.normal(2.0)) * 1e-3;  // log-normal over decades, as e_f or u_peak
    all.push_back(x);
    big.add(x);
    (i % 2 == 0 ? a : b).add(x);
    if (i == 10000) mem_at_1e4 = big.memory_bytes();
  }
  EXPECT_FALSE(big.exact());
  std::sort(all.begin(), all.end());
  for (const double p : {5.0, 50.0, 95.0}) {
    const double exact = all[static_cast<std::size_t>(std::floor(p / 100.0 * static_cast<double>(all.size() - 1)))];
    EXPECT_NEAR(big.percentile(p), exact, 1.01 * QuantileSketch::kRelativeAccuracy * exact) << p;
  }
  EXPECT_EQ(big.max(), all.back());
  EXPECT_LT(big.memory_bytes(), 256U * 1024U);           // buckets, not values
  EXPECT_LT(big.memory_bytes(), 2 * mem_at_1e4 + 4096);  // 20x the values, not 20x the memory
  a.merge(b);
  for (const double p : {5.0, 50.0, 95.0}) EXPECT_EQ(a.percentile(p), big.percentile(p)) << p;
  EXPECT_EQ(a.count(), big.count());
}

// summary.json's memory does not grow with the rows: 10^5 synthetic rows through SummaryBuilder, its
// sketches' heap bytes measured directly at 2 10^4 and at 10^5 rows.
TEST(CampaignSummary, MemoryIsBoundedInTheRowCount) {
  Manifest m;
  m.controllers = {"sofbc", "ofbc"};
  m.runs = 50000;
  m.selection = "all";
  m.tol_m = 0.2;
  m.tol_curve_m = {0.1, 0.2, 0.3};
  SummaryBuilder b(m);
  ASSERT_EQ(b.header("run,controller,e_final1_m,e_final2_m,rms_e1_table3_m,rms_e2_table3_m,u_peak_V,"
                     "saturated_fraction,convergence_time_s,nan,diverged,never_converged,success,e_window_m,"
                     "u_window_peak_V,settle_time_s,tracks,limit_ok"),
            "");
  sim::Rng rng(3);
  std::size_t at_2e4 = 0;
  char line[512];
  for (int i = 0; i < 100000; ++i) {
    const double e = std::exp(rng.normal(1.0)) * 0.1, u = std::exp(rng.normal(1.0)) * 10.0;
    std::snprintf(line, sizeof line, "%d,%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,0,0,0,%d,%.17g,%.17g,%.17g,%d,1",
                  i / 2, i % 2 == 0 ? "sofbc" : "ofbc", e, e / 2, e, e, u, rng.uniform(), 100 * rng.uniform(),
                  e <= 0.2 ? 1 : 0, e, u, 100 * rng.uniform(), e <= 0.2 ? 1 : 0);
    ASSERT_EQ(b.add(line), "") << i;
    if (i == 20000) at_2e4 = b.memory_bytes();
  }
  std::string err;
  const std::string js = b.json(err);
  EXPECT_EQ(err, "");
  EXPECT_NE(js.find("\"rows\": 100000"), std::string::npos);
  EXPECT_LT(b.memory_bytes(), 4U * 1024U * 1024U);
  EXPECT_LT(b.memory_bytes(), at_2e4 + at_2e4 / 2);
  std::printf("summary sketches: %zu bytes at 2e4 rows, %zu bytes at 1e5 rows\n", at_2e4, b.memory_bytes());
}

// The reset after a control gap: full forgets theta_hat, observer keeps it and restarts the observer from
// the next measurement (Section 3.1: y_hat = y), none changes nothing.
TEST(ControllerReset, FullObserverNone) {
  control::ControllerConfig cc;
  cc.kind = control::ControllerKind::kOfbc;
  const control::Vec4 theta0 = cc.ofbc.adaptive.theta_hat_init;
  auto run = [&](control::TrackingController& c, double t0) {
    control::ControlOutput out;
    control::Measurement meas;
    for (int k = 0; k < 50; ++k) {
      meas.y_m = control::Vec2(10.0 + 0.01 * k, 5.0);
      meas.phi_rad = 0.1;
      EXPECT_EQ(c.step(t0 + 0.02 * k, 0.02, meas, out), control::StepStatus::kOk);
    }
    return out;
  };
  control::TrackingController ref(cc);
  const control::ControlOutput learnt = run(ref, 0.0);
  ASSERT_NE(learnt.theta_hat, theta0);  // Eq. 18 has moved it
  control::Measurement jump;
  jump.y_m = control::Vec2(12.0, 6.0);
  jump.phi_rad = 0.1;
  for (const auto policy :
       {control::ControllerReset::kFull, control::ControllerReset::kObserver, control::ControllerReset::kNone}) {
    control::TrackingController c(cc);
    (void)run(c, 0.0);
    control::ControlOutput before;
    control::TrackingController probe = c;
    ASSERT_EQ(probe.step(1.0, 0.02, jump, before), control::StepStatus::kOk);
    c.reset(policy);
    c.reset(policy);  // twice in a row (a gap of several cycles) is the same reset
    control::ControlOutput out;
    ASSERT_EQ(c.step(1.0, 0.02, jump, out), control::StepStatus::kOk);
    switch (policy) {
      case control::ControllerReset::kFull:
        EXPECT_EQ(out.theta_hat, theta0);
        EXPECT_EQ(out.yhat_m, jump.y_m);
        break;
      case control::ControllerReset::kObserver:
        EXPECT_EQ(out.theta_hat, before.theta_hat);
        EXPECT_EQ(out.yhat_m, jump.y_m);
        break;
      case control::ControllerReset::kNone:
        EXPECT_EQ(out.theta_hat, before.theta_hat);
        EXPECT_EQ(out.yhat_m, before.yhat_m);
        EXPECT_NE(out.yhat_m, jump.y_m);
        break;
    }
  }
}

}  // namespace
}  // namespace wmr::campaign
