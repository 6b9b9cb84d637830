// The firmware's scenario -> controller mapping (firmware/runtime/scenario_config.hpp) must equal sim's
// (sim/scenario.cpp), or a lockstep run would not reproduce wmr-sim.
#include "firmware/runtime/scenario_config.hpp"

#include <gtest/gtest.h>

#include "sim/scenario.hpp"

namespace wmr::runtime {
namespace {

// Field by field (the structs have padding: no memcmp).
void expect_same(const control::AdaptiveBoundGains& a, const control::AdaptiveBoundGains& b) {
  EXPECT_EQ(a.gamma, b.gamma);
  EXPECT_EQ(a.sigma, b.sigma);
  EXPECT_EQ(a.theta0, b.theta0);
  EXPECT_EQ(a.theta_hat_init, b.theta_hat_init);
}

void expect_same(const control::ControllerConfig& a, const control::ControllerConfig& b) {
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.sofbc.k1, b.sofbc.k1);
  EXPECT_EQ(a.sofbc.k2, b.sofbc.k2);
  EXPECT_EQ(a.sofbc.lambda, b.sofbc.lambda);
  EXPECT_EQ(a.sofbc.kd, b.sofbc.kd);
  EXPECT_EQ(a.sofbc.eps_t, b.sofbc.eps_t);
  EXPECT_EQ(a.sofbc.nu, b.sofbc.nu);
  EXPECT_EQ(a.sofbc.sat.bound, b.sofbc.sat.bound);
  EXPECT_EQ(a.sofbc.sat.slope, b.sofbc.sat.slope);
  expect_same(a.sofbc.adaptive, b.sofbc.adaptive);
  EXPECT_EQ(a.ofbc.k1, b.ofbc.k1);
  EXPECT_EQ(a.ofbc.k2, b.ofbc.k2);
  EXPECT_EQ(a.ofbc.lambda, b.ofbc.lambda);
  EXPECT_EQ(a.ofbc.kd, b.ofbc.kd);
  EXPECT_EQ(a.ofbc.eps_t, b.ofbc.eps_t);
  expect_same(a.ofbc.adaptive, b.ofbc.adaptive);
  EXPECT_EQ(a.geometry.wheel_radius_m, b.geometry.wheel_radius_m);
  EXPECT_EQ(a.geometry.half_track_m, b.geometry.half_track_m);
  EXPECT_EQ(a.geometry.lookahead_m, b.geometry.lookahead_m);
  for (double t : {0.0, 1.0, 33.3, 139.98}) {
    EXPECT_EQ(a.trajectory.sample(t).position_m, b.trajectory.sample(t).position_m);
    EXPECT_EQ(a.trajectory.sample(t).acceleration_mps2, b.trajectory.sample(t).acceleration_mps2);
  }
}

// Every scenario and controller, two values of nu.
TEST(ScenarioConfig, MatchesSim) {
  for (const char* name : {"fig3", "s1", "s2"}) {
    for (auto kind : {control::ControllerKind::kSofbc, control::ControllerKind::kOfbc}) {
      for (double nu : {1.0, 0.1}) {
        SCOPED_TRACE(name);
        control::ControllerConfig fw;
        ASSERT_TRUE(scenario_controller_config(name, kind, nu, fw));
        expect_same(fw, sim::scenario_controller(*sim::find_scenario(name), kind, nu));
      }
    }
  }
}

// Unknown names are refused.
TEST(ScenarioConfig, UnknownName) {
  control::ControllerConfig c;
  EXPECT_FALSE(scenario_controller_config("s3", control::ControllerKind::kSofbc, 1.0, c));
}

}  // namespace
}  // namespace wmr::runtime
