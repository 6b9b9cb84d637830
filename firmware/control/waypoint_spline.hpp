// A fixed-capacity C2 trajectory through timed waypoints (issue 11 item 3), one per program.
//
// Scheme (chosen for the SOFBC, which needs y_d' and y_d'' continuous, Assumption 2):
//  - per axis, a CUBIC SPLINE in time through the waypoints, clamped with zero velocity at the first and
//    the last waypoint; its knot second derivatives M_i come from the tridiagonal system of the spline
//    (continuity of y', y'' at every interior knot), solved ONCE in build() by the Thomas algorithm in
//    place (no scratch beyond the knot arrays; the matrix is strictly diagonally dominant, so no pivoting);
//  - every segment is then evaluated as the QUINTIC Hermite interpolant of (position, velocity,
//    acceleration) at its two knots. On an interior segment this is exactly the cubic (a cubic is the
//    unique quintic with those six values); on the FIRST and the LAST segment the end knot's
//    acceleration is set to 0 instead of the cubic's, so those two segments are quintic blends.
// Guarantee: y_d, y_d' and y_d'' are continuous for ALL t (C2 on the whole real line): before the first
// waypoint the first point is held, after the last the last point is held, both with zero velocity and
// zero acceleration, and the end segments start/stop with zero velocity AND zero acceleration, so there
// is no jump of y_d'' at the ends either. (y_d''' jumps at the knots, as for any cubic spline.)
// Derivatives are analytic (the Hermite basis' derivatives), not finite differences.
//
// Capacity and memory: kCapacity = 1024 waypoints; per waypoint t (1 double) + position, velocity and
// acceleration (3 x Vec2) = 7 doubles = 56 bytes, so sizeof(WaypointSpline) = 57,360 bytes (57,344 of
// knot data + count, flag, padding). Too many points: add() returns kFull and leaves the spline unchanged.
//
// Storage: ONE object per program, in static storage (e.g. program_waypoint_spline() of
// firmware/config/waypoint_file.hpp); Trajectory::waypoints() keeps only a pointer to it, so copies of
// Trajectory / ControllerConfig / CycleConfig never copy the 57 KB. The spline must outlive every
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

class WaypointSpline {
 public:
  static constexpr std::size_t kCapacity = 1024;  // waypoints (see the file comment for the memory cost)
  static constexpr std::size_t kBytesPerWaypoint = 7 * sizeof(double);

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

  // y_d(t), y_d'(t), y_d''(t); the ends are held outside [t_0, t_{n-1}].
  [[nodiscard]] ReferenceSample sample(double t_s) const;

 private:
  template <std::size_t N>
  [[nodiscard]] static std::array<Vec2, N> zeros() {
    std::array<Vec2, N> a;
    a.fill(Vec2::Zero());  // {} would leave the Eigen vectors uninitialised
    return a;
  }

  std::array<double, kCapacity> time_s_{};
  std::array<Vec2, kCapacity> point_m_ = zeros<kCapacity>();
  std::array<Vec2, kCapacity> velocity_mps_ = zeros<kCapacity>();       // y_d' at the knots
  std::array<Vec2, kCapacity> acceleration_mps2_ = zeros<kCapacity>();  // y_d'' at the knots
  std::size_t count_ = 0;
  bool built_ = false;
};

}  // namespace wmr::control
