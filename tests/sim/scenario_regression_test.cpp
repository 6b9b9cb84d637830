// Scenario regression against the paper's Table III (Section 4.3.2): SOFBC Scenarios 1 and 2 and the
// OFBC of Eq. 54 in Scenario 1, RK4 plant at 1 ms, noise 1e-3 m, nu = 1, seed 1.
// Tolerances from issue 3: SOFBC rms rows and e_M,2 within 5 %, e_f below 0.1 m; OFBC rms rows within 10 %.
//
// Fast plant (sanitizer builds: WMR_SCENARIO_FAST_PLANT is defined by tests/sim/CMakeLists.txt; or
// WMR_SCENARIO_FAST_PLANT=1 in the environment, to check the mode in a release build): the plant is
// integrated with one RK4 step per 20 ms control period instead of twenty 1 ms steps (20 times fewer
// model evaluations), the scenarios keep their full length and every test keeps its Table III assertions
// (measured: every Table III index within 0.5 % of the 1 ms plant; Euler at 20 ms would not do for the
// OFBC: rms u_as 12 % above the paper's). The 1 ms RK4 reference of SofbcEuler20msPlantCloseToRk4 covers
// the first 20 s there.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "sim/closed_loop.hpp"
#include "sim/scenario.hpp"

namespace wmr::sim {
namespace {

bool fast_plant() {
#if defined(WMR_SCENARIO_FAST_PLANT)
  return true;
#else
  const char* e = std::getenv("WMR_SCENARIO_FAST_PLANT");
  return e != nullptr && std::strcmp(e, "1") == 0;
#endif
}

PlantOptions euler_20ms() {
  PlantOptions o;
  o.integrator = Integrator::kEuler;
  o.step_s = 0.02;
  return o;
}

// The plant of the regression runs: the paper's RK4 at 1 ms, or the fast plant (see the file comment).
PlantOptions regression_plant() {
  PlantOptions o;
  if (fast_plant()) o.step_s = 0.02;  // RK4, one step per control period
  return o;
}

Metrics run(const std::string& name, control::ControllerKind kind, const PlantOptions& po = regression_plant(),
            const PlantParams& pp = PlantParams{}, double tf_s = 0.0) {
  const Scenario s = *find_scenario(name);
  Plant plant(pp, po, s.initial_pose);
  control::TrackingController c(scenario_controller(s, kind, 1.0));
  ClosedLoopOptions o;
  o.tf_s = tf_s > 0.0 ? tf_s : s.default_tf_s;
  return run_closed_loop(plant, c, o).metrics;
}

void expect_within(const Vec2& got, const Vec2& paper, double rel, const char* what) {
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(got(j), paper(j), rel * paper(j)) << what << "[" << j << "] got " << got(j) << " paper " << paper(j);
  }
}

TEST(ScenarioRegression, SofbcScenario1MatchesTable3) {  // 111/17.8 m, 48/45.8 V, 48/45.8 V, e_M2 12.5 m
  const Metrics m = run("s1", control::ControllerKind::kSofbc);
  EXPECT_NEAR(m.t_final, 140.0, 1e-9);
  expect_within(m.rms_e_table3, Vec2{111.0, 17.8}, 0.05, "rms_e");
  expect_within(m.rms_u_table3, Vec2{48.0, 45.8}, 0.05, "rms_u");
  expect_within(m.rms_u_sat_table3, Vec2{48.0, 45.8}, 0.05, "rms_u_sat");
  EXPECT_NEAR(m.e_max(1), 12.5, 0.05 * 12.5);
  EXPECT_NEAR(m.e_max(0), 45.3, 0.05 * 45.3);
  EXPECT_LT(m.e_final(0), 0.1);
  EXPECT_LT(m.e_final(1), 0.1);
}

TEST(ScenarioRegression, SofbcScenario2MatchesTable3) {  // 1935.5/189.1 m, 104.5/103.1 V, e_M2 92.5 m
  const Metrics m = run("s2", control::ControllerKind::kSofbc);
  EXPECT_NEAR(m.t_final, 400.0, 1e-9);
  expect_within(m.rms_e_table3, Vec2{1935.5, 189.1}, 0.05, "rms_e");
  expect_within(m.rms_u_table3, Vec2{104.5, 103.1}, 0.05, "rms_u");
  expect_within(m.rms_u_sat_table3, Vec2{104.5, 103.1}, 0.05, "rms_u_sat");
  EXPECT_NEAR(m.e_max(1), 92.5, 0.05 * 92.5);
  EXPECT_NEAR(m.e_max(0), 495.3, 0.05 * 495.3);
  EXPECT_LT(m.e_final(0), 0.1);
  EXPECT_LT(m.e_final(1), 0.1);
}

TEST(ScenarioRegression, SofbcCommandLimitNeverExceeds24VAtEqualAccuracyInScenario2) {
  // The paper's SOFBC asks for > 24 V briefly in Scenario 2 (nu = 1); with the direction-preserving
  // command limit it never does, and the tracking indices stay within 1 % of the paper's law.
  const Scenario s = *find_scenario("s2");
  ClosedLoopOptions o;
  o.tf_s = s.default_tf_s;
  Plant paper_plant(PlantParams{}, regression_plant(), s.initial_pose);
  control::TrackingController paper(scenario_controller(s, control::ControllerKind::kSofbc, 1.0));
  const Metrics a = run_closed_loop(paper_plant, paper, o).metrics;
  control::ControllerConfig cfg = scenario_controller(s, control::ControllerKind::kSofbc, 1.0);
  cfg.sofbc.command_limit_V = 24.0;
  Plant limited_plant(PlantParams{}, regression_plant(), s.initial_pose);
  control::TrackingController limited(cfg);
  const Metrics b = run_closed_loop(limited_plant, limited, o).metrics;
  ASSERT_GT(a.u_peak.maxCoeff(), 24.0);  // the paper's law does exceed the limit here
  EXPECT_LE(b.u_peak.maxCoeff(), 24.0);
  EXPECT_EQ(b.saturated_fraction, 0.0);
  expect_within(b.rms_e_table3, a.rms_e_table3, 0.01, "rms_e limited vs paper");
  EXPECT_LT(b.e_final(0), 0.1);
  EXPECT_LT(b.e_final(1), 0.1);
}

TEST(ScenarioRegression, OfbcScenario1MatchesTable3) {  // 65.6/39.9 m, 10946/4694 V, 74.9/72.8 V
  const Metrics m = run("s1", control::ControllerKind::kOfbc);
  expect_within(m.rms_e_table3, Vec2{65.6, 39.9}, 0.10, "rms_e");
  expect_within(m.rms_u_table3, Vec2{10946.0, 4694.0}, 0.10, "rms_u");
  expect_within(m.rms_u_sat_table3, Vec2{74.9, 72.8}, 0.10, "rms_u_sat");
  EXPECT_GT(m.saturated_fraction, 0.05);  // the OFBC does saturate (Fig. 4c)
}

TEST(ScenarioRegression, SofbcFig3ConvergesWithinTheLimit) {  // Section 4.2: tracks without saturation
  const Metrics m = run("fig3", control::ControllerKind::kSofbc);
  EXPECT_LT(m.e_final(0), 0.1);
  EXPECT_LT(m.e_final(1), 0.1);
  EXPECT_EQ(m.saturated_fraction, 0.0);
  EXPECT_LE(m.u_peak.maxCoeff(), 24.0);
}

TEST(ScenarioRegression, SofbcEuler20msPlantCloseToRk4) {  // the paper's stated method barely changes the SOFBC
  const double tf_s = fast_plant() ? 20.0 : 0.0;           // fast plant: the RK4 reference over the first 20 s
  const Metrics a = run("s1", control::ControllerKind::kSofbc, PlantOptions{}, PlantParams{}, tf_s);
  const Metrics b = run("s1", control::ControllerKind::kSofbc, euler_20ms(), PlantParams{}, tf_s);
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(b.rms_e_table3(j), a.rms_e_table3(j), 0.01 * a.rms_e_table3(j));
    EXPECT_NEAR(b.rms_u_table3(j), a.rms_u_table3(j), 0.01 * a.rms_u_table3(j));
  }
  EXPECT_NE(a.rms_e_table3, b.rms_e_table3);  // it is a different plant integration
}

TEST(ScenarioRegression, SofbcToleratesTwentyPercentMismatch) {  // model-free: +-20 % dynamics still converge
  for (const double pct : {-20.0, 20.0}) {
    const Metrics m = run("s1", control::ControllerKind::kSofbc, regression_plant(), with_mismatch(PlantParams{}, pct));
    EXPECT_LT(m.e_final.maxCoeff(), 0.15) << pct;
    EXPECT_NEAR(m.rms_e_table3(0), 111.0, 0.05 * 111.0) << pct;
  }
}

}  // namespace
}  // namespace wmr::sim
