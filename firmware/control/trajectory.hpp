// Reference trajectories y_d(t) with analytic first and second derivatives (Assumption 2).
// A tagged value type (no virtual calls, no heap): the kind selects which parameter block is used.
#pragma once

#include "firmware/control/reference.hpp"
#include "firmware/control/waypoint_spline.hpp"

namespace wmr::control {

// Eq. 53: y_d1 = x_g + R sin(c1 w t) + R cos(c2 w t), y_d2 = y_g + R sin(c2 w t) + R cos(c1 w t).
struct PaperTrajectoryParams {
  double center_x_m = 2.5;     // x_g
  double center_y_m = 5.5;     // y_g
  double radius_m = 2.0;       // R
  double omega_radps = 0.05;   // omega_r
  double c1 = 2.0;
  double c2 = 1.0;
};

// Circle of radius R about (cx, cy): angle = phase + w t (counter-clockwise for w > 0).
struct CircleParams {
  double center_x_m = 0.0;
  double center_y_m = 0.0;
  double radius_m = 2.0;
  double omega_radps = 0.1;
  double phase_rad = 0.0;
};

// Straight line at constant velocity: y_d = start + velocity t.
struct LineParams {
  double start_x_m = 0.0;
  double start_y_m = 0.0;
  double velocity_x_mps = 0.2;
  double velocity_y_mps = 0.0;
};

// Figure-eight (lemniscate of Gerono): x = cx + A sin(w t), y = cy + B sin(2 w t) / 2.
struct FigureEightParams {
  double center_x_m = 0.0;
  double center_y_m = 0.0;
  double amplitude_x_m = 3.0;  // A
  double amplitude_y_m = 3.0;  // B
  double omega_radps = 0.05;
};

class Trajectory {
 public:
  enum class Kind : unsigned char { kPaper, kCircle, kLine, kFigureEight, kWaypoints };

  Trajectory() = default;  // the paper's Eq. 53 with its default parameters
  static Trajectory paper(const PaperTrajectoryParams& p = {});
  static Trajectory circle(const CircleParams& p);
  static Trajectory line(const LineParams& p);
  static Trajectory figure_eight(const FigureEightParams& p);
  static Trajectory waypoints(const WaypointSpline& spline);

  [[nodiscard]] Kind kind() const { return kind_; }
  [[nodiscard]] ReferenceSample sample(double t_s) const;

 private:
  Kind kind_ = Kind::kPaper;
  PaperTrajectoryParams paper_{};
  CircleParams circle_{};
  LineParams line_{};
  FigureEightParams eight_{};
  WaypointSpline spline_{};
};

}  // namespace wmr::control
