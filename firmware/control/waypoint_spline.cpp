#include "firmware/control/waypoint_spline.hpp"

#include <cmath>

namespace wmr::control {

WaypointSpline::AddResult WaypointSpline::add(double t_s, const Vec2& point_m) {
  if (!std::isfinite(t_s) || !point_m.allFinite()) return AddResult::kNotFinite;
  if (count_ == kCapacity) return AddResult::kFull;
  if (count_ > 0 && !(t_s > time_s_[count_ - 1])) return AddResult::kTimeNotIncreasing;
  time_s_[count_] = t_s;
  point_m_[count_] = point_m;
  ++count_;
  return AddResult::kOk;
}

Vec2 WaypointSpline::tangent(std::size_t i) const {
  if (i == 0 || i + 1 >= count_) return Vec2::Zero();  // rest at both ends
  // Catmull-Rom (non-uniform times): central difference of the neighbours.
  return (point_m_[i + 1] - point_m_[i - 1]) / (time_s_[i + 1] - time_s_[i - 1]);
}

ReferenceSample WaypointSpline::sample(double t_s) const {
  ReferenceSample out;
  if (count_ == 0) return out;
  if (count_ == 1 || t_s <= time_s_[0]) {
    out.position_m = point_m_[0];
    return out;
  }
  if (t_s >= time_s_[count_ - 1]) {
    out.position_m = point_m_[count_ - 1];
    return out;
  }
  std::size_t i = 0;
  while (t_s >= time_s_[i + 1]) ++i;  // count_ <= 16: a linear scan is cheapest
  const double h = time_s_[i + 1] - time_s_[i];
  const double u = (t_s - time_s_[i]) / h;
  const Vec2 p0 = point_m_[i];
  const Vec2 p1 = point_m_[i + 1];
  const Vec2 m0 = tangent(i) * h;  // tangents in the unit parameter u
  const Vec2 m1 = tangent(i + 1) * h;
  // Cubic Hermite basis and its derivatives in u.
  const double u2 = u * u;
  const double u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
  const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
  const double a00 = 12 * u - 6, a10 = 6 * u - 4, a01 = -12 * u + 6, a11 = 6 * u - 2;
  out.position_m = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
  out.velocity_mps = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h;
  out.acceleration_mps2 = (a00 * p0 + a10 * m0 + a01 * p1 + a11 * m1) / (h * h);
  return out;
}

}  // namespace wmr::control
