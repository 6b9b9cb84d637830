// SOFBC (Eqs. 12-20): bad input leaves the state alone, extreme inputs stay finite and bounded, the
// observer converges, sigma-modification pulls theta_hat toward theta0, |u| within its analytic bound.
#include "firmware/control/sofbc.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "firmware/control/trajectory.hpp"

namespace wmr::control {
namespace {

class SofbcTest : public ::testing::Test {
 protected:
  // Deterministic uniform samples in [lo, hi) (64-bit LCG, top 53 bits): reproducible random states.
  struct Uniform {
    std::uint64_t seed;
    double operator()(double lo, double hi) {
      seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
      return lo + (hi - lo) * static_cast<double>(seed >> 11) * 0x1.0p-53;
    }
  };

  void SetUp() override {
    meas_.y_m = Vec2{15.0, 12.0};
    meas_.phi_rad = -0.5;
    state_ = sofbc_initial_state(config_.gains, meas_);
    ref_ = Trajectory::paper().sample(0.0);
  }
  static bool same(const SofbcState& a, const SofbcState& b) {
    return a.yhat_m == b.yhat_m && a.yo_hat_dot_mps == b.yo_hat_dot_mps && a.theta_hat == b.theta_hat;
  }
  SofbcConfig config_{};
  SofbcState state_{};
  Measurement meas_{};
  ReferenceSample ref_{};
  SofbcOutput out_{};
  static constexpr double kDt_s = 0.02;
};

TEST_F(SofbcTest, InitialConditionsFollowSection31) {
  // y_hat(0) = y(0), y_hat'(0) = 0, theta_hat(0) = [1, 0, 0, 0].
  EXPECT_EQ(state_.yhat_m, meas_.y_m);
  EXPECT_EQ(state_.yo_hat_dot_mps, Vec2::Zero());
  EXPECT_EQ(state_.theta_hat, (Vec4{1, 0, 0, 0}));
  ASSERT_EQ(sofbc_step(config_, state_, meas_, ref_, kDt_s, out_), StepStatus::kOk);
  EXPECT_EQ(out_.z_m, Vec2::Zero());
  EXPECT_EQ(out_.yhat_dot_mps, Vec2::Zero());
}

TEST_F(SofbcTest, NonPositiveOrNonFiniteDtIsRejectedAndStateUnchanged) {
  // dt <= 0, NaN or Inf: kBadDt, nothing changes.
  const SofbcState before = state_;
  for (double dt : {0.0, -0.02, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(sofbc_step(config_, state_, meas_, ref_, dt, out_), StepStatus::kBadDt);
    EXPECT_TRUE(same(before, state_));
  }
}

TEST_F(SofbcTest, NonFiniteMeasurementOrReferenceIsRejectedAndStateUnchanged) {
  // NaN/Inf anywhere in the inputs: kNonFiniteInput, nothing changes.
  const SofbcState before = state_;
  Measurement bad = meas_;
  bad.y_m(1) = std::nan("");
  EXPECT_EQ(sofbc_step(config_, state_, bad, ref_, kDt_s, out_), StepStatus::kNonFiniteInput);
  bad = meas_;
  bad.phi_rad = std::numeric_limits<double>::infinity();
  EXPECT_EQ(sofbc_step(config_, state_, bad, ref_, kDt_s, out_), StepStatus::kNonFiniteInput);
  ReferenceSample bad_ref = ref_;
  bad_ref.acceleration_mps2(0) = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(sofbc_step(config_, state_, meas_, bad_ref, kDt_s, out_), StepStatus::kNonFiniteInput);
  EXPECT_TRUE(same(before, state_));
}

TEST_F(SofbcTest, ExtremeErrorsGiveFiniteBoundedCommands) {
  // 500 m errors and 1e6 m coordinates: the command is finite and within the analytic bound.
  for (double scale : {500.0, 1e6}) {
    Measurement far = meas_;
    far.y_m = Vec2{scale, -scale};
    SofbcState s = sofbc_initial_state(config_.gains, far);
    s.yo_hat_dot_mps = Vec2{-scale, scale};  // a wild observer state too
    for (int k = 0; k < 50; ++k) {
      ASSERT_EQ(sofbc_step(config_, s, far, ref_, kDt_s, out_), StepStatus::kOk);
      ASSERT_TRUE(out_.u_V.allFinite());
      const Vec2 bound = sofbc_command_bound_V(config_, out_.rho_hat, far.phi_rad);
      EXPECT_LE(std::abs(out_.u_V(0)), bound(0) * (1 + 1e-12));
      EXPECT_LE(std::abs(out_.u_V(1)), bound(1) * (1 + 1e-12));
    }
  }
}

TEST_F(SofbcTest, CommandStaysWithinAnalyticBoundOverManyStates) {
  // |u_i| <= sum_j |B2^-1_ij| (K1_j + 2 K2_j + |rho_hat|) for pseudo-random states and headings.
  Uniform uniform{12345};
  for (int i = 0; i < 2000; ++i) {
    Measurement m{Vec2{uniform(-100, 100), uniform(-100, 100)}, uniform(-10, 10)};
    SofbcState s;
    s.yhat_m = m.y_m + Vec2{uniform(-2, 2), uniform(-2, 2)};
    s.yo_hat_dot_mps = Vec2{uniform(-5, 5), uniform(-5, 5)};
    s.theta_hat = Vec4{uniform(0, 10), uniform(0, 10), uniform(0, 10), uniform(0, 10)};
    ASSERT_EQ(sofbc_step(config_, s, m, Trajectory::paper().sample(uniform(0, 400)), kDt_s, out_), StepStatus::kOk);
    const Vec2 bound = sofbc_command_bound_V(config_, out_.rho_hat, m.phi_rad);
    EXPECT_LE(std::abs(out_.u_V(0)), bound(0) * (1 + 1e-12));
    EXPECT_LE(std::abs(out_.u_V(1)), bound(1) * (1 + 1e-12));
  }
}

TEST_F(SofbcTest, CommandLimitHoldsForEveryStateAndHeading) {
  // With command_limit_V = 24, |u_i| <= 24 V however large rho_hat grows (rho_hat up to 1e6 here).
  config_.gains.command_limit_V = 24.0;
  Uniform uniform{99};
  double worst_V = 0.0;
  for (int i = 0; i < 5000; ++i) {
    Measurement m{Vec2{uniform(-500, 500), uniform(-500, 500)}, uniform(-10, 10)};
    SofbcState s;
    s.yhat_m = m.y_m + Vec2{uniform(-5, 5), uniform(-5, 5)};
    s.yo_hat_dot_mps = Vec2{uniform(-50, 50), uniform(-50, 50)};
    s.theta_hat = Vec4{uniform(0, 1e6), uniform(0, 1e3), uniform(0, 10), uniform(0, 1e3)};
    ASSERT_EQ(sofbc_step(config_, s, m, Trajectory::paper().sample(uniform(0, 400)), kDt_s, out_), StepStatus::kOk);
    worst_V = std::max(worst_V, out_.u_V.cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst_V, 24.0);
  EXPECT_GT(worst_V, 20.0);  // the limit is used, not just trivially met
}

TEST_F(SofbcTest, CommandLimitKeepsDirectionAndOnlyActsAboveTheLimit) {
  // Below the limit the command is the paper's; above it, it is scaled (same direction, peak = limit).
  EXPECT_EQ(config_.gains.command_limit_V, 0.0);  // the paper's law by default
  SofbcConfig limited = config_;
  limited.gains.command_limit_V = 24.0;
  SofbcState a = state_, b = state_;
  SofbcOutput oa, ob;
  ASSERT_EQ(sofbc_step(config_, a, meas_, ref_, kDt_s, oa), StepStatus::kOk);
  ASSERT_EQ(sofbc_step(limited, b, meas_, ref_, kDt_s, ob), StepStatus::kOk);
  ASSERT_LT(oa.u_V.cwiseAbs().maxCoeff(), 24.0);
  EXPECT_EQ(oa.u_V, ob.u_V);

  SofbcState big = state_;
  big.theta_hat = Vec4{500.0, 0.0, 0.0, 0.0};  // rho_hat = 500: the paper's law asks for > 24 V
  SofbcState big_limited = big;
  ASSERT_EQ(sofbc_step(config_, big, meas_, ref_, kDt_s, oa), StepStatus::kOk);
  ASSERT_EQ(sofbc_step(limited, big_limited, meas_, ref_, kDt_s, ob), StepStatus::kOk);
  ASSERT_GT(oa.u_V.cwiseAbs().maxCoeff(), 24.0);
  EXPECT_NEAR(ob.u_V.cwiseAbs().maxCoeff(), 24.0, 1e-12);
  EXPECT_NEAR(oa.u_V(0) * ob.u_V(1) - oa.u_V(1) * ob.u_V(0), 0.0, 1e-9);  // parallel
  EXPECT_GT(oa.u_V.dot(ob.u_V), 0.0);                                     // same sense
}

TEST_F(SofbcTest, ObserverConvergesOnSmoothSignal) {
  // With y(t) a smooth known signal, y_hat -> y and y_hat' -> y' (the velocity is never measured).
  const Trajectory sig = Trajectory::circle({1.0, 2.0, 1.5, 0.3, 0.0});
  Measurement m{sig.sample(0.0).position_m, 0.0};
  SofbcState s = sofbc_initial_state(config_.gains, m);
  for (int k = 0; k <= 1500; ++k) {
    const double t = k * kDt_s;
    m.y_m = sig.sample(t).position_m;
    ASSERT_EQ(sofbc_step(config_, s, m, sig.sample(t), kDt_s, out_), StepStatus::kOk);
  }
  const ReferenceSample truth = sig.sample(1500 * kDt_s);
  EXPECT_LT(out_.z_m.norm(), 5e-3);
  EXPECT_LT((out_.yhat_dot_mps - truth.velocity_mps).norm(), 0.02);
}

TEST_F(SofbcTest, SigmaModificationPullsThetaTowardTheta0WhenFilteredErrorIsZero) {
  // r1 + r2 = 0 (y = y_hat = y_d, y_hat' = y_d'): theta_hat' = -Gamma sigma (theta_hat - theta0) exactly.
  config_.gains.adaptive.theta0 = Vec4{0.5, 2.0, -1.0, 0.0};
  SofbcState s;
  s.yhat_m = ref_.position_m;
  s.yo_hat_dot_mps = ref_.velocity_mps;
  s.theta_hat = Vec4{3.0, 1.0, 4.0, 1.0};
  const Measurement m{ref_.position_m, 0.3};
  const Vec4 before = s.theta_hat;
  ASSERT_EQ(sofbc_step(config_, s, m, ref_, kDt_s, out_), StepStatus::kOk);
  EXPECT_NEAR(out_.r_sum_mps.norm(), 0.0, 1e-12);
  const AdaptiveBoundGains& a = config_.gains.adaptive;
  const Vec4 expected = before - kDt_s * a.gamma.cwiseProduct(a.sigma.cwiseProduct(before - a.theta0));
  EXPECT_TRUE(s.theta_hat.isApprox(expected, 1e-14));
  for (int i = 0; i < 4; ++i) {
    EXPECT_LE(std::abs(s.theta_hat(i) - a.theta0(i)), std::abs(before(i) - a.theta0(i)));
  }
}

}  // namespace
}  // namespace wmr::control
