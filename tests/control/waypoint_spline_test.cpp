// WaypointSpline (issue 11 item 3): C2 everywhere (position, velocity, acceleration continuous at every
// knot and at both ends), analytic derivatives against finite differences, interior segments are the
// clamped cubic spline, the static capacity boundary (1024 ok, 1025 refused), Trajectory keeps a pointer.
#include "firmware/control/waypoint_spline.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "firmware/control/trajectory.hpp"

namespace wmr::control {
namespace {

// An irregular route: uneven times, sharp and gentle turns.
WaypointSpline& route() {
  static WaypointSpline sp;
  sp.clear();
  const double pts[][3] = {{0.0, 0.0, 0.0},  {2.0, 0.5, 0.1},   {3.5, 1.0, 0.8},   {7.0, 1.2, 2.0},
                           {8.0, 0.4, 2.6},  {12.5, -1.0, 2.0}, {13.0, -1.2, 1.7}, {18.0, 0.0, 0.0},
                           {21.0, 2.0, -1.0}, {30.0, 3.0, 0.5}};
  for (const auto& p : pts) EXPECT_EQ(sp.add(p[0], Vec2{p[1], p[2]}), WaypointSpline::AddResult::kOk);
  EXPECT_EQ(sp.build(), WaypointSpline::BuildResult::kOk);
  return sp;
}

TEST(WaypointSpline, PassesThroughEveryWaypoint) {
  const WaypointSpline& sp = route();
  for (std::size_t i = 0; i < sp.size(); ++i) {
    EXPECT_LT((sp.sample(sp.time_s(i)).position_m - sp.point_m(i)).norm(), 1e-12) << "knot " << i;
  }
}

TEST(WaypointSpline, ContinuousPositionVelocityAccelerationAtKnotsAndEnds) {
  // Left and right limits at every knot (the two ends included: the hold joins with zero velocity and
  // zero acceleration) agree to O(eps) for y, y' and y''.
  const WaypointSpline& sp = route();
  const double eps = 1e-7;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    const double t = sp.time_s(i);
    const ReferenceSample l = sp.sample(t - eps), r = sp.sample(t + eps);
    EXPECT_LT((l.position_m - r.position_m).norm(), 1e-5) << "knot " << i;
    EXPECT_LT((l.velocity_mps - r.velocity_mps).norm(), 1e-5) << "knot " << i;
    EXPECT_LT((l.acceleration_mps2 - r.acceleration_mps2).norm(), 1e-4) << "knot " << i;
  }
  // The ends: held point, zero velocity, zero acceleration outside, and the segment tends to them.
  for (const double t : {sp.start_time_s(), sp.end_time_s()}) {
    const ReferenceSample at = sp.sample(t);
    EXPECT_EQ(at.velocity_mps, Vec2::Zero());
    EXPECT_EQ(at.acceleration_mps2, Vec2::Zero());
    const double inside = t == sp.start_time_s() ? t + 1e-6 : t - 1e-6;
    EXPECT_LT(sp.sample(inside).acceleration_mps2.norm(), 1e-3);
  }
  // A discontinuity would be seen: the acceleration does change across the route.
  EXPECT_GT(sp.sample(3.5).acceleration_mps2.norm(), 0.05);
}

TEST(WaypointSpline, AnalyticDerivativesMatchFiniteDifferences) {
  const WaypointSpline& sp = route();
  const double h = 1e-5;
  int checked = 0;
  for (double t = -1.0; t < 31.0; t += 0.0731) {
    const ReferenceSample s = sp.sample(t), a = sp.sample(t + h), b = sp.sample(t - h);
    const Vec2 v_fd = (a.position_m - b.position_m) / (2 * h);
    const Vec2 a_fd = (a.velocity_mps - b.velocity_mps) / (2 * h);
    EXPECT_LT((v_fd - s.velocity_mps).norm(), 1e-6) << "t=" << t;
    EXPECT_LT((a_fd - s.acceleration_mps2).norm(), 1e-5) << "t=" << t;
    ++checked;
  }
  EXPECT_GT(checked, 400);
}

TEST(WaypointSpline, InteriorSegmentsAreTheCubicSpline) {
  // On an interior segment y'' is linear in t (a cubic): y''(mid) = (y''(t_i) + y''(t_{i+1})) / 2.
  // The end segments are quintic blends (zero end acceleration): there it is not linear in general.
  const WaypointSpline& sp = route();
  for (std::size_t i = 1; i + 2 < sp.size(); ++i) {
    const double t0 = sp.time_s(i), t1 = sp.time_s(i + 1);
    const Vec2 a0 = sp.sample(t0).acceleration_mps2, a1 = sp.sample(t1 - 1e-12).acceleration_mps2;
    const Vec2 am = sp.sample(0.5 * (t0 + t1)).acceleration_mps2;
    EXPECT_LT((am - 0.5 * (a0 + a1)).norm(), 1e-9) << "segment " << i;
  }
}

TEST(WaypointSpline, TwoPointsAreAQuinticRestToRest) {
  static WaypointSpline sp;
  sp.clear();
  ASSERT_EQ(sp.add(0.0, Vec2{0, 0}), WaypointSpline::AddResult::kOk);
  ASSERT_EQ(sp.add(10.0, Vec2{1, 2}), WaypointSpline::AddResult::kOk);
  ASSERT_EQ(sp.build(), WaypointSpline::BuildResult::kOk);
  const ReferenceSample mid = sp.sample(5.0);
  EXPECT_NEAR(mid.position_m(0), 0.5, 1e-12);
  EXPECT_NEAR(mid.velocity_mps(0), 1.875 * 0.1, 1e-12);  // peak of the quintic smoothstep: 15/8 dp/T
  EXPECT_NEAR(mid.acceleration_mps2(1), 0.0, 1e-12);
}

TEST(WaypointSpline, CapacityBoundary1024AcceptedThe1025thRefused) {
  static WaypointSpline sp;
  sp.clear();
  for (std::size_t i = 0; i < WaypointSpline::kCapacity; ++i) {
    const double t = static_cast<double>(i) * 0.5;
    ASSERT_EQ(sp.add(t, Vec2{std::cos(0.01 * t), std::sin(0.01 * t)}), WaypointSpline::AddResult::kOk) << i;
  }
  EXPECT_EQ(WaypointSpline::kCapacity, 1024u);
  EXPECT_EQ(sp.add(1e6, Vec2{0, 0}), WaypointSpline::AddResult::kFull);
  EXPECT_EQ(sp.size(), 1024u);  // unchanged by the refused point
  ASSERT_EQ(sp.build(), WaypointSpline::BuildResult::kOk);
  // The bisection finds the right segment everywhere: the curve goes through every knot, and between
  // knots it stays on the (smooth) circle arc it samples.
  for (std::size_t i = 0; i < sp.size(); i += 37) {
    EXPECT_LT((sp.sample(sp.time_s(i)).position_m - sp.point_m(i)).norm(), 1e-12);
    if (i > 0 && i + 2 < sp.size()) {
      const double t = sp.time_s(i) + 0.25;
      EXPECT_LT((sp.sample(t).position_m - Vec2{std::cos(0.01 * t), std::sin(0.01 * t)}).norm(), 1e-6);
    }
  }
  EXPECT_EQ(sp.sample(1e9).position_m, sp.point_m(1023));
}

TEST(WaypointSpline, UnbuiltOrEmptyHoldsAndBadPointsAreRefused) {
  static WaypointSpline sp;
  sp.clear();
  EXPECT_EQ(sp.build(), WaypointSpline::BuildResult::kEmpty);
  EXPECT_EQ(sp.sample(1.0).position_m, Vec2::Zero());
  ASSERT_EQ(sp.add(0.0, Vec2{1, 2}), WaypointSpline::AddResult::kOk);
  EXPECT_EQ(sp.add(0.0, Vec2{1, 2}), WaypointSpline::AddResult::kTimeNotIncreasing);
  EXPECT_EQ(sp.add(-1.0, Vec2{1, 2}), WaypointSpline::AddResult::kTimeNotIncreasing);
  EXPECT_EQ(sp.add(std::nan(""), Vec2{1, 2}), WaypointSpline::AddResult::kNotFinite);
  EXPECT_EQ(sp.add(1.0, Vec2{HUGE_VAL, 2}), WaypointSpline::AddResult::kNotFinite);
  ASSERT_EQ(sp.add(1.0, Vec2{3, 2}), WaypointSpline::AddResult::kOk);
  EXPECT_FALSE(sp.built());
  EXPECT_EQ(sp.sample(0.5).position_m, (Vec2{1, 2}));  // not built: holds the first point
  ASSERT_EQ(sp.build(), WaypointSpline::BuildResult::kOk);
  EXPECT_NEAR(sp.sample(0.5).position_m(0), 2.0, 1e-12);
  EXPECT_EQ(sp.sample(std::nan("")).position_m, (Vec2{1, 2}));  // NaN time: the first point, no garbage
}

TEST(WaypointSpline, StoredOnceTrajectoryKeepsAPointer) {
  // Memory cost as documented; Trajectory stays small (the spline is not copied into it).
  EXPECT_EQ(WaypointSpline::kBytesPerWaypoint, 56u);
  EXPECT_GE(sizeof(WaypointSpline), WaypointSpline::kCapacity * WaypointSpline::kBytesPerWaypoint);
  EXPECT_LE(sizeof(WaypointSpline), WaypointSpline::kCapacity * WaypointSpline::kBytesPerWaypoint + 32);
  EXPECT_LT(sizeof(Trajectory), 256u);
  const WaypointSpline& sp = route();
  const Trajectory a = Trajectory::waypoints(sp);
  const Trajectory b = a;  // NOLINT: the copy refers to the same spline
  EXPECT_EQ(b.spline(), &sp);
  EXPECT_EQ(b.kind(), Trajectory::Kind::kWaypoints);
  EXPECT_EQ(b.sample(4.2).position_m, sp.sample(4.2).position_m);
  std::printf("sizeof(WaypointSpline) = %zu bytes, sizeof(Trajectory) = %zu bytes\n", sizeof(WaypointSpline),
              sizeof(Trajectory));
}

}  // namespace
}  // namespace wmr::control
