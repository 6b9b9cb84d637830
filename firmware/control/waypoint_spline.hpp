// A fixed-capacity C2 trajectory through timed waypoints, one per program.
//
// Scheme (chosen for the SOFBC, which needs y_d' and y_d'' continuous, Assumption 2):
//  - per axis, a CUBIC SPLINE in time through the waypoints, clamped with zero velocity at the first and
//    the last waypoint; its knot second derivatives M_i come from the tridiagonal system of the spline
//    (continuity of y', y'' at every interior knot), solved ONCE in build() by the Thomas algorithm;
//  - every segment is then evaluated as the QUINTIC Hermite interpolant of (position, velocity,
//    acceleration) at its two knots. On an interior segment this is the cubic (a cubic is the unique
//    quintic with those six values); on the FIRST and the LAST segment the end knot's acceleration is set
//    to 0 instead of the cubic's, so those two segments are quintic blends.
// Guarantee: y_d, y_d' and y_d'' are continuous for ALL t (C2 on the whole real line): before the first
// waypoint the first point is held, after the last the last point is held, both with zero velocity and
// zero acceleration, and the end segments start/stop with zero velocity AND zero acceleration, so there
// is no jump of y_d'' at the ends either. (y_d''' jumps at the knots, as for any cubic spline.)
// Continuity holds by construction, whatever the rounding of the stored values: the two segments that
// meet at knot i read the same stored p_i and M_i and compute the knot velocity v_i with the same
// expression from the same stored values (knot_velocity() below), so position, velocity and
// acceleration of both sides at t_i are the Hermite end values p_i, v_i, M_i of one and the same knot.
// Derivatives are analytic (the Hermite basis' derivatives), not finite differences.
//
// Storage (what a knot keeps): t_i (double), p_i (2 doubles) and M_i (2 x AccelScalar). The knot
// velocity is NOT stored: the cubic's y'(t_i) = (p_{i+1} - p_i) / h_i - h_i (2 M_i + M_{i+1}) / 6 follows
// from the knot and its right neighbour, so sample() computes v_i and v_{i+1} from knots i..i+2.
// WaypointSpline (the one the programs use) keeps M in float: 32 bytes per waypoint, sizeof =
// 32,784 bytes for kCapacity = 1024 (was 56 bytes, 57,360, with v and a stored as doubles).
// Cost of float M: the curve is the quintic-Hermite/cubic spline through the exact waypoints (p and t are
// doubles; positions at the knots are exact) whose knot second derivatives are M_i rounded to float
// (relative 2^-24 = 6e-8), the knot velocities following from the rounded M. Against the double-M
// spline (BasicWaypointSpline<double>, bit-identical to the former 56-byte implementation) y'' moves by
// at most 1e-6 max|M| (measured 3.3e-7 on an irregular route, 1.1e-7 on 1024 random points), y' by
// 1e-6 max|M| h_max and y by 1e-6 max|M| h_max^2 (measured 2.3e-8 m on a 30 s route; 9.3e-7 m on 1024
// random points with |M| up to 417 m/s^2); on an interior segment y'' is linear to 1.2e-7 of max|y''|
// instead of exactly (tests/control/waypoint_spline_test.cpp). Continuity (C2) is unaffected (see above).
// Too many points: add() returns kFull and leaves the spline unchanged.
//
// build(): the Thomas algorithm in double, without a scratch array per knot: the forward sweep keeps
// its carry (c'_i, d'_i) only every kSolveBlock knots (a checkpoint, on the stack); the back
// substitution recomputes each block's forward values from its checkpoint (the same operations, so the
// same bits) into a block buffer on the stack, and runs M_i = d'_i - c'_i M_{i+1} in double; only the
// final M_i is rounded to AccelScalar. Stack: (kCapacity / kSolveBlock + kSolveBlock) carries of 32 bytes
// = 2 KiB, once at start-up; cost two forward sweeps instead of one.
//
// Storage: ONE object per program, in static storage (e.g. program_waypoint_spline() of
// firmware/config/waypoint_file.hpp); Trajectory::waypoints() keeps only a pointer to it, so copies of
// Trajectory / ControllerConfig / CycleConfig never copy the 32 KB. The spline must outlive every
// Trajectory made from it and must not be changed while one is sampled (build it at start-up, before the
// loop starts; it is read-only afterwards).
//
// Sampling: sample() is const and deterministic (a function of t only: replay gives the same bits);
// segment search by bisection, O(log n) (at most 10 comparisons for 1024 points).
#pragma once

#include <array>
#include <cstddef>

#include "firmware/control/reference.hpp"

namespace wmr::control {

template <typename AccelScalar>
class BasicWaypointSpline {
 public:
  static constexpr std::size_t kCapacity = 1024;  // waypoints (see the file comment for the memory cost)
  static constexpr std::size_t kBytesPerWaypoint = sizeof(double) + sizeof(Vec2) + 2 * sizeof(AccelScalar);
  static constexpr std::size_t kSolveBlock = 32;  // build(): knots per checkpoint of the forward sweep

  enum class AddResult : unsigned char { kOk, kFull, kTimeNotIncreasing, kNotFinite };
  enum class BuildResult : unsigned char { kOk, kEmpty };

  // Append a waypoint at time t_s (strictly after the previous one). Invalidates build().
  AddResult add(double t_s, const Vec2& point_m);
  // Solve the spline (O(n), once, at start-up). Needed before sample() returns the curve; without it
  // sample() holds the first waypoint.
  BuildResult build();
  void clear() {
    count_ = 0;
    built_ = false;
  }
  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] bool built() const { return built_; }
  [[nodiscard]] double time_s(std::size_t i) const { return time_s_[i]; }
  [[nodiscard]] const Vec2& point_m(std::size_t i) const { return point_m_[i]; }
  [[nodiscard]] double start_time_s() const { return count_ == 0 ? 0.0 : time_s_[0]; }
  [[nodiscard]] double end_time_s() const { return count_ == 0 ? 0.0 : time_s_[count_ - 1]; }
  // The stored knot second derivative M_i (the cubic's y''(t_i); the two end segments blend to 0 instead).
  [[nodiscard]] Vec2 knot_second_derivative(std::size_t i) const {
    return Vec2{static_cast<double>(accel_mps2_[i][0]), static_cast<double>(accel_mps2_[i][1])};
  }

  // y_d(t), y_d'(t), y_d''(t); the ends are held outside [t_0, t_{n-1}].
  [[nodiscard]] ReferenceSample sample(double t_s) const;

 private:
  struct Carry {  // the Thomas forward sweep at one knot: c'_i, d'_i (both axes)
    double c = 0.0;
    Vec2 d = Vec2::Zero();
  };
  [[nodiscard]] Vec2 slope(std::size_t i) const {  // dp_i / h_i, m/s
    return (point_m_[i + 1] - point_m_[i]) / (time_s_[i + 1] - time_s_[i]);
  }
  [[nodiscard]] Carry forward_row(std::size_t i, const Carry& prev) const;
  // y'(t_i) of the cubic of segment i (i + 1 < count_), from the stored p, t and M.
  [[nodiscard]] Vec2 knot_velocity(std::size_t i) const {
    const double h = time_s_[i + 1] - time_s_[i];
    return slope(i) - h * (2.0 * knot_second_derivative(i) + knot_second_derivative(i + 1)) / 6.0;
  }
  template <std::size_t N>
  [[nodiscard]] static std::array<Vec2, N> zeros() {
    std::array<Vec2, N> a;
    a.fill(Vec2::Zero());  // {} would leave the Eigen vectors uninitialised
    return a;
  }

  std::array<double, kCapacity> time_s_{};
  std::array<Vec2, kCapacity> point_m_ = zeros<kCapacity>();
  std::array<std::array<AccelScalar, 2>, kCapacity> accel_mps2_{};  // M_i = y''(t_i) of the cubic spline
  std::size_t count_ = 0;
  bool built_ = false;
};

extern template class BasicWaypointSpline<float>;
extern template class BasicWaypointSpline<double>;

// The programs' spline: M in float, 32 bytes per waypoint. BasicWaypointSpline<double> (40 bytes per
// waypoint) is the exact reference the tests measure the float rounding against.
using WaypointSpline = BasicWaypointSpline<float>;

}  // namespace wmr::control
