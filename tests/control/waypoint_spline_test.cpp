// WaypointSpline (issue 11 item 3): C2 everywhere (position, velocity, acceleration continuous at every
// knot and at both ends), analytic derivatives against finite differences, interior segments are the
// clamped cubic spline, the static capacity boundary (1024 ok, 1025 refused), Trajectory keeps a pointer;
// the storage (t, p, M per knot; M in float) against the former implementation (t, p, v, a as doubles):
// with M in double bit for bit the same curve, with M in float within the float rounding (printed).
#include "firmware/control/waypoint_spline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "tests/control/waypoint_spline_reference.hpp"

#include "firmware/control/trajectory.hpp"

namespace wmr::control {
namespace {

// An irregular route: uneven times, sharp and gentle turns.
WaypointSpline& route() {
  static WaypointSpline sp;
  sp.clear();
  const double pts[][3] = {{0.0, 0.0, 0.0},   {2.0, 0.5, 0.1},   {3.5, 1.0, 0.8},  {7.0, 1.2, 2.0},   {8.0, 0.4, 2.6},
                           {12.5, -1.0, 2.0}, {13.0, -1.2, 1.7}, {18.0, 0.0, 0.0}, {21.0, 2.0, -1.0}, {30.0, 3.0, 0.5}};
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

// A route of the irregular kind as route(), in either storage.
template <typename Spline>
Spline& route_as() {
  static Spline sp;
  sp.clear();
  const double pts[][3] = {{0.0, 0.0, 0.0},   {2.0, 0.5, 0.1},   {3.5, 1.0, 0.8},  {7.0, 1.2, 2.0},   {8.0, 0.4, 2.6},
                           {12.5, -1.0, 2.0}, {13.0, -1.2, 1.7}, {18.0, 0.0, 0.0}, {21.0, 2.0, -1.0}, {30.0, 3.0, 0.5}};
  for (const auto& p : pts) EXPECT_EQ(sp.add(p[0], Vec2{p[1], p[2]}), Spline::AddResult::kOk);
  EXPECT_EQ(sp.build(), Spline::BuildResult::kOk);
  return sp;
}

// On an interior segment y'' is linear in t (a cubic): y''(mid) = (y''(t_i) + y''(t_{i+1})) / 2.
// The end segments are quintic blends (zero end acceleration): there it is not linear in general.
// max_dev: the largest deviation from linear, relative to the largest |y''| at the knots.
template <typename Spline>
double interior_deviation_from_cubic() {
  const Spline& sp = route_as<Spline>();
  double dev = 0.0, max_a = 0.0;
  for (std::size_t i = 1; i + 2 < sp.size(); ++i) {
    const double t0 = sp.time_s(i), t1 = sp.time_s(i + 1);
    const Vec2 a0 = sp.sample(t0).acceleration_mps2, a1 = sp.sample(t1 - 1e-12).acceleration_mps2;
    const Vec2 am = sp.sample(0.5 * (t0 + t1)).acceleration_mps2;
    dev = std::fmax(dev, (am - 0.5 * (a0 + a1)).norm());
    max_a = std::fmax(max_a, std::fmax(a0.norm(), a1.norm()));
  }
  EXPECT_GT(max_a, 0.1);
  return dev / max_a;
}

TEST(WaypointSpline, InteriorSegmentsAreTheCubicSpline) {
  // Exactly (to 1e-9) with M in double; with M in float the quintic through the rounded knot values is the
  // cubic to within the rounding (the knot velocities follow the rounded M): below 1e-6 relative.
  EXPECT_LT(interior_deviation_from_cubic<BasicWaypointSpline<double>>(), 1e-9);
  const double dev_f = interior_deviation_from_cubic<WaypointSpline>();
  std::printf("float M: interior y'' deviates from linear by %.3g of max |y''|\n", dev_f);
  EXPECT_LT(dev_f, 1e-6);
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
  EXPECT_EQ(WaypointSpline::kBytesPerWaypoint, 32u);  // t, p (doubles), M (floats)
  EXPECT_EQ(BasicWaypointSpline<double>::kBytesPerWaypoint, 40u);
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

// Routes for the comparisons with the former implementation: the irregular route, 2 and 3 points, the
// full capacity on a circle with uniform times, and a random full-capacity route with random times.
template <typename Spline>
void fill_route(Spline& sp, int which) {
  sp.clear();
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> dt(0.05, 5.0), dxy(-3.0, 3.0);
  switch (which) {
    case 0: {
      const double pts[][3] = {{0.0, 0.0, 0.0},   {2.0, 0.5, 0.1},   {3.5, 1.0, 0.8},   {7.0, 1.2, 2.0},
                               {8.0, 0.4, 2.6},   {12.5, -1.0, 2.0}, {13.0, -1.2, 1.7}, {18.0, 0.0, 0.0},
                               {21.0, 2.0, -1.0}, {30.0, 3.0, 0.5}};
      for (const auto& p : pts) (void)sp.add(p[0], Vec2{p[1], p[2]});
      break;
    }
    case 1:
      (void)sp.add(1.0, Vec2{0.5, -0.25});
      (void)sp.add(4.0, Vec2{2.0, 1.0});
      break;
    case 2:
      (void)sp.add(0.0, Vec2{0.0, 0.0});
      (void)sp.add(3.0, Vec2{1.0, 2.0});
      (void)sp.add(4.5, Vec2{-1.0, 2.5});
      break;
    case 3:
      for (std::size_t i = 0; i < Spline::kCapacity; ++i) {
        const double t = static_cast<double>(i) * 0.5;
        (void)sp.add(t, Vec2{10.0 * std::cos(0.05 * t), 10.0 * std::sin(0.05 * t)});
      }
      break;
    default: {
      double t = 0.0;
      Vec2 p = Vec2::Zero();
      for (std::size_t i = 0; i < Spline::kCapacity; ++i) {
        (void)sp.add(t, p);
        t += dt(rng);
        p += Vec2{dxy(rng), dxy(rng)};
      }
      break;
    }
  }
  EXPECT_EQ(sp.build(), Spline::BuildResult::kOk);
}
constexpr int kRoutes = 5;

bool same_bits(const Vec2& a, const Vec2& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 2) == 0; }

// The sample times of a route: many points per segment (uneven), the knots themselves, and beyond the ends.
template <typename Fn>
void for_sample_times(double t0, double t1, Fn fn) {
  const double span = t1 - t0;
  for (int k = -20; k <= 20020; ++k) fn(t0 + span * (static_cast<double>(k) / 20000.0) + 1e-7 * (k % 7));
}

TEST(WaypointSpline, DoubleStorageIsBitIdenticalToTheFormerImplementation) {
  // t, p, M stored, v computed from the neighbours, Thomas sweep in checkpointed blocks: with M in double
  // every sample (position, velocity, acceleration) has exactly the former 56-byte implementation's bits.
  static BasicWaypointSpline<double> now;
  static test::ReferenceWaypointSpline before;
  for (int route_id = 0; route_id < kRoutes; ++route_id) {
    fill_route(now, route_id);
    fill_route(before, route_id);
    ASSERT_EQ(now.size(), before.size());
    long mismatches = 0, samples = 0;
    auto cmp = [&](double t) {
      const ReferenceSample a = now.sample(t), b = before.sample(t);
      ++samples;
      if (!same_bits(a.position_m, b.position_m) || !same_bits(a.velocity_mps, b.velocity_mps) ||
          !same_bits(a.acceleration_mps2, b.acceleration_mps2)) {
        ++mismatches;
      }
    };
    for_sample_times(now.start_time_s(), now.end_time_s(), cmp);
    for (std::size_t i = 0; i < now.size(); ++i) cmp(now.time_s(i));
    EXPECT_EQ(mismatches, 0) << "route " << route_id << ", " << samples << " samples";
    EXPECT_GT(samples, 20000);
  }
}

TEST(WaypointSpline, FloatSecondDerivativesChangeTheCurveOnlyByTheirRounding) {
  // The programs' spline keeps M in float. Against the exact (double) spline, on the same routes: the
  // knots are still exact, and y, y', y'' move by the float rounding of M only. Bounds relative to the
  // route's largest |M| (the rounding is 2^-24 |M| = 6e-8 |M|; the knot velocities computed from the rounded
  // M and the Hermite basis amplify it a few times): |dy''| <= 1e-6 max|M|, |dy'| <= 1e-6 max|M| h_max,
  // |dy| <= 1e-6 max|M| h_max^2. The measured maxima are printed.
  static WaypointSpline f;
  static BasicWaypointSpline<double> d;
  for (int route_id = 0; route_id < kRoutes; ++route_id) {
    fill_route(f, route_id);
    fill_route(d, route_id);
    double max_m = 0.0, h_max = 0.0;
    for (std::size_t i = 0; i < d.size(); ++i) {
      max_m = std::fmax(max_m, d.knot_second_derivative(i).cwiseAbs().maxCoeff());
      if (i + 1 < d.size()) h_max = std::fmax(h_max, d.time_s(i + 1) - d.time_s(i));
      EXPECT_EQ(f.sample(f.time_s(i)).position_m, d.point_m(i)) << "knot " << i << " exact";
    }
    double dp = 0.0, dv = 0.0, da = 0.0;
    for_sample_times(d.start_time_s(), d.end_time_s(), [&](double t) {
      const ReferenceSample a = f.sample(t), b = d.sample(t);
      dp = std::fmax(dp, (a.position_m - b.position_m).cwiseAbs().maxCoeff());
      dv = std::fmax(dv, (a.velocity_mps - b.velocity_mps).cwiseAbs().maxCoeff());
      da = std::fmax(da, (a.acceleration_mps2 - b.acceleration_mps2).cwiseAbs().maxCoeff());
    });
    std::printf(
        "route %d (%zu points): max |M| %.3g m/s^2, max h %.3g s; float M moves y by %.3g m, y' by %.3g m/s, "
        "y'' by %.3g m/s^2 (relative to max|M|: %.3g)\n",
        route_id, d.size(), max_m, h_max, dp, dv, da, max_m > 0 ? da / max_m : 0.0);
    const double tol = 1e-6 * max_m;
    EXPECT_LE(da, tol) << "route " << route_id;
    EXPECT_LE(dv, tol * h_max) << "route " << route_id;
    EXPECT_LE(dp, tol * h_max * h_max) << "route " << route_id;
    if (route_id >= 3) {
      EXPECT_GT(da, 0.0) << "the rounding is visible (the test can fail)";
    }
  }
}

}  // namespace
}  // namespace wmr::control
