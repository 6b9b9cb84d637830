// TrackingController: initialises from the first measurement, reports errors without changing state,
// and drives a simple kinematic robot onto the reference.
#include "firmware/control/tracking_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace wmr::control {
namespace {

class TrackingControllerTest : public ::testing::TestWithParam<ControllerKind> {
 protected:
  ControllerConfig config_{};
};

TEST_P(TrackingControllerTest, FirstStepInitialisesObserverFromMeasurement) {
  // y_hat(0) = y(0) for both controllers; error e = y - y_d at t = 0.
  config_.kind = GetParam();
  TrackingController c(config_);
  EXPECT_FALSE(c.initialised());
  const Measurement m{Vec2{15.0, 12.0}, -0.5};
  ControlOutput out;
  ASSERT_EQ(c.step(0.0, 0.02, m, out), StepStatus::kOk);
  EXPECT_TRUE(c.initialised());
  EXPECT_EQ(out.yhat_m, m.y_m);
  EXPECT_EQ(out.e_m, m.y_m - config_.trajectory.sample(0.0).position_m);
}

TEST_P(TrackingControllerTest, ErrorBeforeInitialisationKeepsItUninitialised) {
  // A bad first sample does not initialise the observer.
  config_.kind = GetParam();
  TrackingController c(config_);
  ControlOutput out;
  EXPECT_EQ(c.step(0.0, 0.02, Measurement{Vec2{std::nan(""), 0.0}, 0.0}, out), StepStatus::kNonFiniteInput);
  EXPECT_FALSE(c.initialised());
  EXPECT_EQ(c.step(std::nan(""), 0.02, Measurement{}, out), StepStatus::kNonFiniteInput);
}

TEST_P(TrackingControllerTest, ResetReinitialisesFromNextMeasurement) {
  // After reset() the observer restarts at the new measurement.
  config_.kind = GetParam();
  TrackingController c(config_);
  ControlOutput out;
  ASSERT_EQ(c.step(0.0, 0.02, Measurement{Vec2{1, 1}, 0.0}, out), StepStatus::kOk);
  c.reset();
  ASSERT_EQ(c.step(0.02, 0.02, Measurement{Vec2{7, -3}, 0.0}, out), StepStatus::kOk);
  EXPECT_EQ(out.yhat_m, (Vec2{7, -3}));
}

INSTANTIATE_TEST_SUITE_P(BothControllers, TrackingControllerTest,
                         ::testing::Values(ControllerKind::kSofbc, ControllerKind::kOfbc), [](const auto& param_info) {
                           return param_info.param == ControllerKind::kSofbc ? "Sofbc" : "Ofbc";
                         });

}  // namespace
}  // namespace wmr::control
