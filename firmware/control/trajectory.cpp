#include "firmware/control/trajectory.hpp"

#include <cmath>

namespace wmr::control {

Trajectory Trajectory::paper(const PaperTrajectoryParams& p) {
  Trajectory t;
  t.kind_ = Kind::kPaper;
  t.paper_coeffs_ = PaperTrajectoryCoeffs(p);
  return t;
}
Trajectory Trajectory::circle(const CircleParams& p) {
  Trajectory t;
  t.kind_ = Kind::kCircle;
  t.circle_ = p;
  return t;
}
Trajectory Trajectory::line(const LineParams& p) {
  Trajectory t;
  t.kind_ = Kind::kLine;
  t.line_ = p;
  return t;
}
Trajectory Trajectory::figure_eight(const FigureEightParams& p) {
  Trajectory t;
  t.kind_ = Kind::kFigureEight;
  t.eight_ = p;
  return t;
}
Trajectory Trajectory::waypoints(const WaypointSpline& spline) {
  Trajectory t;
  t.kind_ = Kind::kWaypoints;
  t.spline_ = &spline;
  return t;
}

namespace {

ReferenceSample sample_circle(const CircleParams& p, double t) {
  const double a = p.phase_rad + p.omega_radps * t;
  const double s = std::sin(a), c = std::cos(a);
  const double r = p.radius_m, w = p.omega_radps;
  ReferenceSample out;
  out.position_m = Vec2{p.center_x_m + r * c, p.center_y_m + r * s};
  out.velocity_mps = Vec2{-r * w * s, r * w * c};
  out.acceleration_mps2 = Vec2{-r * w * w * c, -r * w * w * s};
  return out;
}

ReferenceSample sample_line(const LineParams& p, double t) {
  ReferenceSample out;
  out.position_m = Vec2{p.start_x_m + p.velocity_x_mps * t, p.start_y_m + p.velocity_y_mps * t};
  out.velocity_mps = Vec2{p.velocity_x_mps, p.velocity_y_mps};
  return out;
}

ReferenceSample sample_eight(const FigureEightParams& p, double t) {
  const double w = p.omega_radps;
  const double s = std::sin(w * t), c = std::cos(w * t);
  const double s2 = std::sin(2 * w * t), c2 = std::cos(2 * w * t);
  const double ax = p.amplitude_x_m, ay = p.amplitude_y_m;
  ReferenceSample out;
  out.position_m = Vec2{p.center_x_m + ax * s, p.center_y_m + 0.5 * ay * s2};
  out.velocity_mps = Vec2{ax * w * c, ay * w * c2};
  out.acceleration_mps2 = Vec2{-ax * w * w * s, -2 * ay * w * w * s2};
  return out;
}

}  // namespace

ReferenceSample Trajectory::sample_other(double t_s) const {
  switch (kind_) {
    case Kind::kPaper:
      return sample_paper(t_s);
    case Kind::kCircle:
      return sample_circle(circle_, t_s);
    case Kind::kLine:
      return sample_line(line_, t_s);
    case Kind::kFigureEight:
      return sample_eight(eight_, t_s);
    case Kind::kWaypoints:
      return spline_ != nullptr ? spline_->sample(t_s) : ReferenceSample{};
  }
  return ReferenceSample{};
}

}  // namespace wmr::control
