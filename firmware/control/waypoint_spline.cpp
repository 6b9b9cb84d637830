#include "firmware/control/waypoint_spline.hpp"

#include <algorithm>
#include <cmath>

namespace wmr::control {

template <typename AccelScalar>
typename BasicWaypointSpline<AccelScalar>::AddResult BasicWaypointSpline<AccelScalar>::add(double t_s,
                                                                                           const Vec2& point_m) {
  if (!std::isfinite(t_s) || !point_m.allFinite()) return AddResult::kNotFinite;
  if (count_ == kCapacity) return AddResult::kFull;
  if (count_ > 0 && !(t_s > time_s_[count_ - 1])) return AddResult::kTimeNotIncreasing;
  time_s_[count_] = t_s;
  point_m_[count_] = point_m;
  accel_mps2_[count_] = {AccelScalar{0}, AccelScalar{0}};
  ++count_;
  built_ = false;
  return AddResult::kOk;
}

// Clamped cubic spline, unknowns M_i = y''(t_i), end velocities 0:
//   row 0:      2 h_0 M_0 + h_0 M_1                                   = 6 (dp_0 / h_0 - 0)
//   row i:      h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (dp_i / h_i - dp_{i-1} / h_{i-1})
//   row n-1:    h_{n-2} M_{n-2} + 2 h_{n-2} M_{n-1}                   = 6 (0 - dp_{n-2} / h_{n-2})
// Thomas forward sweep, row i from the carry of row i-1: m = b_i - a_i c'_{i-1}, c'_i = c_i / m,
// d'_i = (d_i - a_i d'_{i-1}) / m. (Strictly diagonally dominant: no pivoting, m > 0.)
template <typename AccelScalar>
typename BasicWaypointSpline<AccelScalar>::Carry BasicWaypointSpline<AccelScalar>::forward_row(
    std::size_t i, const Carry& prev) const {
  Carry out;
  if (i == 0) {
    const double h0 = time_s_[1] - time_s_[0];
    const double b0 = 2.0 * h0;
    out.c = h0 / b0;
    out.d = (6.0 * slope(0)) / b0;
    return out;
  }
  const std::size_t n = count_;
  const double h_prev = time_s_[i] - time_s_[i - 1];
  const bool last = i + 1 == n;
  const double h_next = last ? 0.0 : time_s_[i + 1] - time_s_[i];
  const double a = h_prev;
  const double b = 2.0 * (h_prev + h_next);
  const double c = h_next;
  const Vec2 d = 6.0 * ((last ? Vec2::Zero().eval() : slope(i)) - slope(i - 1));
  const double m = b - a * prev.c;
  out.c = c / m;
  out.d = (d - a * prev.d) / m;
  return out;
}

template <typename AccelScalar>
typename BasicWaypointSpline<AccelScalar>::BuildResult BasicWaypointSpline<AccelScalar>::build() {
  built_ = false;
  if (count_ == 0) return BuildResult::kEmpty;
  const std::size_t n = count_;
  if (n == 1) {
    accel_mps2_[0] = {AccelScalar{0}, AccelScalar{0}};
    built_ = true;
    return BuildResult::kOk;
  }
  constexpr std::size_t kBlocks = (kCapacity + kSolveBlock - 1) / kSolveBlock;
  // checkpoint[b]: the carry of row b * kSolveBlock - 1 (the row before block b; unused for b = 0).
  std::array<Carry, kBlocks> checkpoint;
  checkpoint.fill(Carry{});
  {
    Carry prev;
    for (std::size_t i = 0; i < n; ++i) {
      prev = forward_row(i, prev);
      if ((i + 1) % kSolveBlock == 0 && (i + 1) / kSolveBlock < kBlocks) checkpoint[(i + 1) / kSolveBlock] = prev;
    }
  }
  // Back substitution block by block, last block first: M_{n-1} = d'_{n-1}, M_i = d'_i - c'_i M_{i+1}
  // (in double; M_{i+1} is the double value, not the stored one).
  std::array<Carry, kSolveBlock> block;
  block.fill(Carry{});
  Vec2 next = Vec2::Zero();
  for (std::size_t blk = (n + kSolveBlock - 1) / kSolveBlock; blk-- > 0;) {
    const std::size_t begin = blk * kSolveBlock;
    const std::size_t end = std::min(begin + kSolveBlock, n);
    Carry prev = checkpoint[blk];
    for (std::size_t i = begin; i < end; ++i) {
      block[i - begin] = forward_row(i, prev);
      prev = block[i - begin];
    }
    for (std::size_t i = end; i-- > begin;) {
      const Carry& r = block[i - begin];
      const Vec2 m = i + 1 == n ? r.d : (r.d - r.c * next).eval();
      accel_mps2_[i] = {static_cast<AccelScalar>(m(0)), static_cast<AccelScalar>(m(1))};
      next = m;
    }
  }
  built_ = true;
  return BuildResult::kOk;
}

template <typename AccelScalar>
ReferenceSample BasicWaypointSpline<AccelScalar>::sample(double t_s) const {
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
  // Knot values: zero velocity and zero acceleration at the two end knots (the clamp and the quintic
  // blend of the end segments), the cubic's velocity and second derivative at every other knot.
  const bool first_seg = i == 0;
  const bool last_seg = i + 2 == count_;
  const Vec2 zero = Vec2::Zero();
  const Vec2 v0 = (first_seg ? zero : knot_velocity(i)) * h;  // derivatives in the unit parameter u
  const Vec2 v1 = (last_seg ? zero : knot_velocity(i + 1)) * h;
  const Vec2 a0 = (first_seg ? zero : knot_second_derivative(i)) * (h * h);
  const Vec2 a1 = (last_seg ? zero : knot_second_derivative(i + 1)) * (h * h);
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

template class BasicWaypointSpline<float>;
template class BasicWaypointSpline<double>;

}  // namespace wmr::control
