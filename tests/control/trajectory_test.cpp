// Every trajectory kind: analytic first and second derivatives against central finite differences.
#include "firmware/control/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace wmr::control {
namespace {

class TrajectoryTest : public ::testing::TestWithParam<int> {
 protected:
  static Trajectory make(int kind) {
    switch (kind) {
      case 0:
        return Trajectory::paper();
      case 1:
        return Trajectory::circle({1.0, -2.0, 3.0, 0.2, 0.5});
      case 2:
        return Trajectory::line({1.0, 2.0, 0.3, -0.1});
      case 3:
        return Trajectory::figure_eight({0.5, 0.5, 4.0, 2.0, 0.1});
      default: {
        static WaypointSpline sp;  // Trajectory keeps a pointer: the spline outlives it
        sp.clear();
        EXPECT_EQ(sp.add(0.0, Vec2{0, 0}), WaypointSpline::AddResult::kOk);
        EXPECT_EQ(sp.add(10.0, Vec2{2, 1}), WaypointSpline::AddResult::kOk);
        EXPECT_EQ(sp.add(25.0, Vec2{4, -1}), WaypointSpline::AddResult::kOk);
        EXPECT_EQ(sp.add(30.0, Vec2{5, 3}), WaypointSpline::AddResult::kOk);
        EXPECT_EQ(sp.build(), WaypointSpline::BuildResult::kOk);
        return Trajectory::waypoints(sp);
      }
    }
  }
};

TEST_P(TrajectoryTest, DerivativesMatchFiniteDifferences) {
  // y_d' and y_d'' agree with central differences of y_d and y_d' at many times.
  const Trajectory tr = make(GetParam());
  const double h = 1e-5;
  for (double t = 0.37; t < 29.0; t += 0.731) {
    const ReferenceSample s = tr.sample(t);
    const ReferenceSample a = tr.sample(t + h), b = tr.sample(t - h);
    const Vec2 v_fd = (a.position_m - b.position_m) / (2 * h);
    const Vec2 a_fd = (a.velocity_mps - b.velocity_mps) / (2 * h);
    EXPECT_TRUE(v_fd.isApprox(s.velocity_mps, 1e-6) || (v_fd - s.velocity_mps).norm() < 1e-8) << "t=" << t;
    EXPECT_TRUE(a_fd.isApprox(s.acceleration_mps2, 1e-5) || (a_fd - s.acceleration_mps2).norm() < 1e-7) << "t=" << t;
  }
}

INSTANTIATE_TEST_SUITE_P(AllKinds, TrajectoryTest, ::testing::Values(0, 1, 2, 3, 4));

TEST(PaperTrajectory, MatchesEquation53AtTimeZero) {
  // Eq. 53 at t = 0: (x_g + R, y_g + R).
  const ReferenceSample s = Trajectory::paper().sample(0.0);
  EXPECT_DOUBLE_EQ(s.position_m(0), 4.5);
  EXPECT_DOUBLE_EQ(s.position_m(1), 7.5);
}

TEST(PaperTrajectory, DoubleAngleAgreesWithLibmToRounding) {
  // c1 = 2 c2: sin/cos(c1 w t) come from the one sincos(c2 w t) by the double-angle identities. Over the
  // longest scenario (400 s, every 20 ms) y_d, y_d', y_d'' agree with Eq. 53 written out with libm's
  // sin/cos(c1 w t) to a few ulp of the 4..8 m coordinates (measured: 1.8e-15). With c1 != 2 c2 both sincos are used, bit for bit.
  const PaperTrajectoryParams p{};
  ASSERT_EQ(p.c1, 2.0 * p.c2);
  PaperTrajectoryParams q = p;
  q.c1 = 3.0;
  const Trajectory tr = Trajectory::paper(p), tr3 = Trajectory::paper(q);
  const double r = p.radius_m;
  double worst = 0.0;
  int differing = 0;
  for (int k = 0; k <= 20000; ++k) {
    const double t = 0.02 * k;
    const double w1 = p.c1 * p.omega_radps, w2 = p.c2 * p.omega_radps;
    const double s1 = std::sin(w1 * t), co1 = std::cos(w1 * t), s2 = std::sin(w2 * t), co2 = std::cos(w2 * t);
    const Vec2 y{p.center_x_m + r * s1 + r * co2, p.center_y_m + r * s2 + r * co1};
    const Vec2 v{r * w1 * co1 - r * w2 * s2, r * w2 * co2 - r * w1 * s1};
    const Vec2 a{-r * w1 * w1 * s1 - r * w2 * w2 * co2, -r * w2 * w2 * s2 - r * w1 * w1 * co1};
    const ReferenceSample got = tr.sample(t);
    worst = std::max({worst, (got.position_m - y).cwiseAbs().maxCoeff(), (got.velocity_mps - v).cwiseAbs().maxCoeff(),
                      (got.acceleration_mps2 - a).cwiseAbs().maxCoeff()});
    differing += got.position_m != y;
    // c1 = 3: the two-sincos path is what it always was.
    const double w13 = q.c1 * q.omega_radps;
    const double s13 = std::sin(w13 * t), co13 = std::cos(w13 * t);
    EXPECT_EQ(tr3.sample(t).position_m, (Vec2{q.center_x_m + r * s13 + r * co2, q.center_y_m + r * s2 + r * co13}))
        << "t=" << t;
  }
  EXPECT_LT(worst, 4e-15);
  RecordProperty("max_abs_difference", std::to_string(worst));
  RecordProperty("samples_with_other_position_bits", differing);
}

TEST(WaypointSpline, RejectsBadWaypointsAndHoldsEnds) {
  // Non-increasing times, non-finite points and overflow are refused; outside the span the ends are held.
  static WaypointSpline sp;  // 32 KB: not on the stack
  EXPECT_EQ(sp.add(1.0, Vec2{1, 1}), WaypointSpline::AddResult::kOk);
  EXPECT_EQ(sp.add(1.0, Vec2{2, 2}), WaypointSpline::AddResult::kTimeNotIncreasing);
  EXPECT_EQ(sp.add(2.0, Vec2{std::nan(""), 2}), WaypointSpline::AddResult::kNotFinite);
  for (std::size_t i = 1; i < WaypointSpline::kCapacity; ++i) {
    EXPECT_EQ(sp.add(1.0 + static_cast<double>(i), Vec2{0, 0}), WaypointSpline::AddResult::kOk);
  }
  EXPECT_EQ(sp.add(100.0, Vec2{0, 0}), WaypointSpline::AddResult::kFull);
  EXPECT_EQ(sp.build(), WaypointSpline::BuildResult::kOk);
  const ReferenceSample before = sp.sample(-5.0);
  EXPECT_EQ(before.position_m, (Vec2{1, 1}));
  EXPECT_EQ(before.velocity_mps, Vec2::Zero());
  EXPECT_EQ(sp.sample(1e6).position_m, Vec2::Zero());
}

}  // namespace
}  // namespace wmr::control
