// The former WaypointSpline (before h2's memory change; 56 bytes per waypoint: t, p, v, a as doubles), kept
// verbatim as the test reference: BasicWaypointSpline<double> must reproduce it bit for bit, and the
// programs' float-M WaypointSpline is measured against it (tests/control/waypoint_spline_test.cpp).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "firmware/control/reference.hpp"

namespace wmr::control::test {

class ReferenceWaypointSpline {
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

inline ReferenceWaypointSpline::AddResult ReferenceWaypointSpline::add(double t_s, const Vec2& point_m) {
  if (!std::isfinite(t_s) || !point_m.allFinite()) return AddResult::kNotFinite;
  if (count_ == kCapacity) return AddResult::kFull;
  if (count_ > 0 && !(t_s > time_s_[count_ - 1])) return AddResult::kTimeNotIncreasing;
  time_s_[count_] = t_s;
  point_m_[count_] = point_m;
  velocity_mps_[count_] = Vec2::Zero();
  acceleration_mps2_[count_] = Vec2::Zero();
  ++count_;
  built_ = false;
  return AddResult::kOk;
}

inline ReferenceWaypointSpline::BuildResult ReferenceWaypointSpline::build() {
  built_ = false;
  if (count_ == 0) return BuildResult::kEmpty;
  const std::size_t n = count_;
  if (n == 1) {
    velocity_mps_[0] = Vec2::Zero();
    acceleration_mps2_[0] = Vec2::Zero();
    built_ = true;
    return BuildResult::kOk;
  }
  // Clamped cubic spline, unknowns M_i = y''(t_i), end velocities 0:
  //   row 0:      2 h_0 M_0 + h_0 M_1                           = 6 (dp_0 / h_0 - 0)
  //   row i:      h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (dp_i / h_i - dp_{i-1} / h_{i-1})
  //   row n-1:    h_{n-2} M_{n-2} + 2 h_{n-2} M_{n-1}           = 6 (0 - dp_{n-2} / h_{n-2})
  // Thomas algorithm: c'_i kept in velocity_mps_[i](0), d'_i in acceleration_mps2_[i], M_i then written
  // over d'_i by the back substitution.
  auto slope = [this](std::size_t i) -> Vec2 {  // dp_i / h_i, m/s
    return (point_m_[i + 1] - point_m_[i]) / (time_s_[i + 1] - time_s_[i]);
  };
  {
    const double h0 = time_s_[1] - time_s_[0];
    const double b0 = 2.0 * h0;
    velocity_mps_[0](0) = h0 / b0;
    acceleration_mps2_[0] = (6.0 * slope(0)) / b0;
  }
  for (std::size_t i = 1; i < n; ++i) {
    const double h_prev = time_s_[i] - time_s_[i - 1];
    const bool last = i + 1 == n;
    const double h_next = last ? 0.0 : time_s_[i + 1] - time_s_[i];
    const double a = h_prev;
    const double b = 2.0 * (h_prev + h_next);
    const double c = h_next;
    const Vec2 d = 6.0 * ((last ? Vec2::Zero().eval() : slope(i)) - slope(i - 1));
    const double m = b - a * velocity_mps_[i - 1](0);
    velocity_mps_[i](0) = c / m;
    acceleration_mps2_[i] = (d - a * acceleration_mps2_[i - 1]) / m;
  }
  for (std::size_t i = n - 1; i-- > 0;) {
    acceleration_mps2_[i] = (acceleration_mps2_[i] - velocity_mps_[i](0) * acceleration_mps2_[i + 1]).eval();
  }
  // Knot velocities of the cubic: y'(t_i) = dp_i / h_i - h_i (2 M_i + M_{i+1}) / 6.
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double h = time_s_[i + 1] - time_s_[i];
    velocity_mps_[i] = slope(i) - h * (2.0 * acceleration_mps2_[i] + acceleration_mps2_[i + 1]) / 6.0;
  }
  // The ends: zero velocity (the clamp; exact instead of rounded) and zero acceleration (the quintic
  // blend of the end segments), so the hold before/after the waypoints joins in C2.
  velocity_mps_[0] = Vec2::Zero();
  velocity_mps_[n - 1] = Vec2::Zero();
  acceleration_mps2_[0] = Vec2::Zero();
  acceleration_mps2_[n - 1] = Vec2::Zero();
  built_ = true;
  return BuildResult::kOk;
}

inline ReferenceSample ReferenceWaypointSpline::sample(double t_s) const {
  ReferenceSample out;
  if (count_ == 0) return out;
  if (!built_ || count_ == 1 || !(t_s > time_s_[0])) {  // NaN t holds the first point too
    out.position_m = point_m_[0];
    return out;
  }
  if (t_s >= time_s_[count_ - 1]) {
    out.position_m = point_m_[count_ - 1];
    return out;
  }
  // Segment i with t_i <= t < t_{i+1} (bisection, O(log n)).
  const double* const first = time_s_.data();
  const std::size_t i = static_cast<std::size_t>(std::upper_bound(first, first + count_, t_s) - first) - 1;
  const double h = time_s_[i + 1] - time_s_[i];
  const double u = (t_s - time_s_[i]) / h;
  const Vec2 dp = point_m_[i + 1] - point_m_[i];
  const Vec2 v0 = velocity_mps_[i] * h;  // derivatives in the unit parameter u
  const Vec2 v1 = velocity_mps_[i + 1] * h;
  const Vec2 a0 = acceleration_mps2_[i] * (h * h);
  const Vec2 a1 = acceleration_mps2_[i + 1] * (h * h);
  // Quintic Hermite basis (p0 + H5 dp + H1 v0 + H2 a0 + H4 v1 + H3 a1) and its u-derivatives.
  const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u;
  const double h5 = 10 * u3 - 15 * u4 + 6 * u5, h5d = 30 * u2 - 60 * u3 + 30 * u4, h5a = 60 * u - 180 * u2 + 120 * u3;
  const double h1 = u - 6 * u3 + 8 * u4 - 3 * u5, h1d = 1 - 18 * u2 + 32 * u3 - 15 * u4,
               h1a = -36 * u + 96 * u2 - 60 * u3;
  const double h2 = 0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5, h2d = u - 4.5 * u2 + 6 * u3 - 2.5 * u4,
               h2a = 1 - 9 * u + 18 * u2 - 10 * u3;
  const double h4 = -4 * u3 + 7 * u4 - 3 * u5, h4d = -12 * u2 + 28 * u3 - 15 * u4, h4a = -24 * u + 84 * u2 - 60 * u3;
  const double h3 = 0.5 * u3 - u4 + 0.5 * u5, h3d = 1.5 * u2 - 4 * u3 + 2.5 * u4, h3a = 3 * u - 12 * u2 + 10 * u3;
  out.position_m = point_m_[i] + h5 * dp + h1 * v0 + h2 * a0 + h4 * v1 + h3 * a1;
  out.velocity_mps = (h5d * dp + h1d * v0 + h2d * a0 + h4d * v1 + h3d * a1) / h;
  out.acceleration_mps2 = (h5a * dp + h1a * v0 + h2a * a0 + h4a * v1 + h3a * a1) / (h * h);
  return out;
}

}  // namespace wmr::control::test
