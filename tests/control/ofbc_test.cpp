// OFBC of Eq. 54-56: same input rules as the SOFBC, finite output for extreme errors, and a command that
// grows with the error (it is not saturated: that is the point of the comparison).
#include "firmware/control/ofbc.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "firmware/control/trajectory.hpp"

namespace wmr::control {
namespace {

class OfbcTest : public ::testing::Test {
 protected:
  void SetUp() override {
    meas_ = Measurement{Vec2{50.0, 20.0}, -3.14};
    state_ = ofbc_initial_state(config_.gains, meas_);
    ref_ = Trajectory::paper().sample(0.0);
  }
  OfbcConfig config_{};
  OfbcState state_{};
  Measurement meas_{};
  ReferenceSample ref_{};
  OfbcOutput out_{};
};

TEST_F(OfbcTest, BadInputIsRejectedAndStateUnchanged) {
  // dt <= 0 and NaN measurements return an error and leave the state as it was.
  const OfbcState before = state_;
  EXPECT_EQ(ofbc_step(config_, state_, meas_, ref_, 0.0, out_), StepStatus::kBadDt);
  Measurement bad = meas_;
  bad.y_m(0) = std::nan("");
  EXPECT_EQ(ofbc_step(config_, state_, bad, ref_, 0.02, out_), StepStatus::kNonFiniteInput);
  EXPECT_EQ(before.yhat_m, state_.yhat_m);
  EXPECT_EQ(before.yo_hat_dot_mps, state_.yo_hat_dot_mps);
  EXPECT_EQ(before.theta_hat, state_.theta_hat);
}

TEST_F(OfbcTest, ExtremeErrorsGiveFiniteCommands) {
  // 1e6 m away: finite, and far above the 24 V a driver can apply.
  Measurement far{Vec2{1e6, 1e6}, 0.0};
  OfbcState s = ofbc_initial_state(config_.gains, far);
  ASSERT_EQ(ofbc_step(config_, s, far, ref_, 0.02, out_), StepStatus::kOk);
  EXPECT_TRUE(out_.u_V.allFinite());
  EXPECT_GT(out_.u_V.cwiseAbs().maxCoeff(), 24.0);
}

TEST_F(OfbcTest, CommandGrowsWithError) {
  // Unsaturated: ten times the position error gives a larger command.
  OfbcState near_state = ofbc_initial_state(config_.gains, Measurement{ref_.position_m + Vec2{1, 1}, 0.0});
  OfbcState far_state = ofbc_initial_state(config_.gains, Measurement{ref_.position_m + Vec2{10, 10}, 0.0});
  OfbcOutput near_out, far_out;
  ASSERT_EQ(ofbc_step(config_, near_state, Measurement{ref_.position_m + Vec2{1, 1}, 0.0}, ref_, 0.02, near_out),
            StepStatus::kOk);
  ASSERT_EQ(ofbc_step(config_, far_state, Measurement{ref_.position_m + Vec2{10, 10}, 0.0}, ref_, 0.02, far_out),
            StepStatus::kOk);
  EXPECT_GT(far_out.u_V.norm(), 5.0 * near_out.u_V.norm());
}

}  // namespace
}  // namespace wmr::control
