// Reference trajectories y_d(t) with analytic first and second derivatives (Assumption 2).
// A tagged value type (no virtual calls, no heap): the kind selects which parameter block is used.
#pragma once

#include <cmath>

#include "firmware/control/reference.hpp"
#include "firmware/control/waypoint_spline.hpp"

namespace wmr::control {

// Eq. 53: y_d1 = x_g + R sin(c1 w t) + R cos(c2 w t), y_d2 = y_g + R sin(c2 w t) + R cos(c1 w t).
struct PaperTrajectoryParams {
  double center_x_m = 2.5;    // x_g
  double center_y_m = 5.5;    // y_g
  double radius_m = 2.0;      // R
  double omega_radps = 0.05;  // omega_r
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

// Eq. 53's constants, formed once per trajectory instead of in every sample (the same products in the
// same order as the formulas).
// double_angle: c1 = 2 c2 exactly (the paper's c1 = 2, c2 = 1). Then w1 = 2 w2 and w1 t = 2 (w2 t) hold
// exactly in floating point (a product by 2 only changes the exponent), so sin(w1 t) and cos(w1 t) follow
// from the one sincos(w2 t) by the double-angle identities sin 2a = 2 sin a cos a and
// cos 2a = (cos a - sin a)(cos a + sin a) (the factored form keeps a small relative error where cos 2a is
// near 0, unlike 1 - 2 sin^2 a). Not always the same last bit as libm's sin/cos of w1 t: the absolute
// error of sin/cos(w1 t) stays at a few ulp of 1; y_d, y_d', y_d'' differ by at most 1.8e-15 (a couple
// of ulp of the 4..8 m coordinates) over the 400 s scenarios (trajectory_test.cpp).
struct PaperTrajectoryCoeffs {
  explicit PaperTrajectoryCoeffs(const PaperTrajectoryParams& p)
      : center_x_m(p.center_x_m),
        center_y_m(p.center_y_m),
        radius_m(p.radius_m),
        w1_radps(p.c1 * p.omega_radps),
        w2_radps(p.c2 * p.omega_radps),
        rw1_mps(radius_m * w1_radps),
        rw2_mps(radius_m * w2_radps),
        rw1w1_mps2(radius_m * w1_radps * w1_radps),
        rw2w2_mps2(radius_m * w2_radps * w2_radps),
        double_angle(p.c1 == 2.0 * p.c2) {}
  double center_x_m, center_y_m, radius_m;  // x_g, y_g, R
  double w1_radps, w2_radps;                // c1 omega_r, c2 omega_r
  double rw1_mps, rw2_mps;                  // R w1, R w2
  double rw1w1_mps2, rw2w2_mps2;            // R w1^2, R w2^2
  bool double_angle;                        // c1 = 2 c2: one sincos per sample (see above)
};

class Trajectory {
 public:
  enum class Kind : unsigned char { kPaper, kCircle, kLine, kFigureEight, kWaypoints };

  Trajectory() = default;  // the paper's Eq. 53 with its default parameters
  static Trajectory paper(const PaperTrajectoryParams& p = {});
  static Trajectory circle(const CircleParams& p);
  static Trajectory line(const LineParams& p);
  static Trajectory figure_eight(const FigureEightParams& p);
  // Keeps a pointer to spline (not a copy: 32 KB): the spline must be built, live in static storage
  // (or otherwise outlive every copy of this Trajectory) and stay unchanged while it is sampled.
  static Trajectory waypoints(const WaypointSpline& spline);
  [[nodiscard]] const WaypointSpline* spline() const { return spline_; }  // nullptr unless kWaypoints

  [[nodiscard]] Kind kind() const { return kind_; }
  // y_d(t), y_d'(t), y_d''(t). The paper's trajectory (the one the loop runs) is inline.
  [[nodiscard]] ReferenceSample sample(double t_s) const {
    return kind_ == Kind::kPaper ? sample_paper(t_s) : sample_other(t_s);
  }

 private:
  // Eq. 53 and its analytic derivatives.
  [[nodiscard]] ReferenceSample sample_paper(double t) const {
    const PaperTrajectoryCoeffs& p = paper_coeffs_;
    double s1 = 0.0, co1 = 0.0, s2 = 0.0, co2 = 0.0;
    sin_cos(p.w2_radps * t, s2, co2);
    if (p.double_angle) {  // w1 t = 2 (w2 t) exactly: double-angle identities (PaperTrajectoryCoeffs)
      s1 = 2.0 * s2 * co2;
      co1 = (co2 - s2) * (co2 + s2);
    } else {
      sin_cos(p.w1_radps * t, s1, co1);
    }
    const double r = p.radius_m;
    ReferenceSample out;
    out.position_m = Vec2{p.center_x_m + r * s1 + r * co2, p.center_y_m + r * s2 + r * co1};
    out.velocity_mps = Vec2{p.rw1_mps * co1 - p.rw2_mps * s2, p.rw2_mps * co2 - p.rw1_mps * s1};
    // -R w^2 s = (-R w w) s exactly: negation commutes with the rounding of the products.
    out.acceleration_mps2 = Vec2{-p.rw1w1_mps2 * s1 - p.rw2w2_mps2 * co2, -p.rw2w2_mps2 * s2 - p.rw1w1_mps2 * co1};
    return out;
  }
  [[nodiscard]] ReferenceSample sample_other(double t_s) const;  // circle, line, figure-eight, waypoints

  Kind kind_ = Kind::kPaper;
  PaperTrajectoryCoeffs paper_coeffs_{PaperTrajectoryParams{}};
  CircleParams circle_{};
  LineParams line_{};
  FigureEightParams eight_{};
  const WaypointSpline* spline_ = nullptr;  // kWaypoints: the program's one spline (not owned)
};

}  // namespace wmr::control
