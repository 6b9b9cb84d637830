// Look-ahead output model of the differential-drive WMR (Section 4.1): the output is the point P_L at
// distance L ahead of P_0 on the body x-axis (Eq. 49). Provides y = h(q), J(q) of Eq. 7 and B2(q)^{-1}
// in closed form. Only geometry enters here (r, b, L): no masses, no motor constants.
#pragma once

#include <cmath>

#include "firmware/control/types.hpp"

namespace wmr::control {

// Table I geometry. Wheel order everywhere: index 0 = right wheel, index 1 = left wheel (rows of X1).
struct RobotGeometry {
  double wheel_radius_m = 0.1;  // r
  double half_track_m = 0.3;    // b (Table I gives 2b = 0.6 m)
  double lookahead_m = 0.15;    // L
};

// y = h(q) = [x0 + L cos(phi), y0 + L sin(phi)]^T (Eq. 49).
[[nodiscard]] inline Vec2 lookahead_point(const RobotGeometry& g, double x0_m, double y0_m, double phi_rad) {
  return Vec2{x0_m + g.lookahead_m * std::cos(phi_rad), y0_m + g.lookahead_m * std::sin(phi_rad)};
}

// J(q) = (dh/dq) S(q) (Eq. 7) with S(q) of Eq. 48: y' = J(q) v, v = [linear m/s, angular rad/s].
//   J = [cos(phi)  -L sin(phi)]
//       [sin(phi)   L cos(phi)]     det J = L > 0, so J is invertible for every heading.
[[nodiscard]] inline Mat2 output_jacobian(const RobotGeometry& g, double phi_rad) {
  const double c = std::cos(phi_rad);
  const double s = std::sin(phi_rad);
  return (Mat2() << c, -g.lookahead_m * s, s, g.lookahead_m * c).finished();
}

// B2(q) = J^{-T}(q) B1 with B1 = X1^T (Eqs. 8, 48), so B2^{-1} = B1^{-1} J^T(q), where
//   B1^{-1} = [r/2   r/(2b)]
//             [r/2  -r/(2b)]
// Closed form, no matrix inversion at run time. Maps the output-space command to wheel voltages.
// The two constants of B1^{-1} J^T, computed once per geometry (the control step uses this form).
struct InputMatrixCoeffs {
  double a = 0.0;  // r/2
  double k = 0.0;  // r L / (2b)
  explicit InputMatrixCoeffs(const RobotGeometry& g)
      : a(0.5 * g.wheel_radius_m), k(0.5 * g.wheel_radius_m * g.lookahead_m / g.half_track_m) {}
};

// B2^{-1} from sin(phi) and cos(phi) (s, c), for a caller that has them already.
[[nodiscard]] inline Mat2 input_matrix_inverse(const InputMatrixCoeffs& coeffs, double s, double c) {
  const double a = coeffs.a;
  const double k = coeffs.k;
  return (Mat2() << a * c - k * s, a * s + k * c,  // right wheel
          a * c + k * s, a * s - k * c)            // left wheel
      .finished();
}

[[nodiscard]] inline Mat2 input_matrix_inverse(const InputMatrixCoeffs& coeffs, double phi_rad) {
  return input_matrix_inverse(coeffs, std::sin(phi_rad), std::cos(phi_rad));
}

[[nodiscard]] inline Mat2 input_matrix_inverse(const RobotGeometry& g, double phi_rad) {
  return input_matrix_inverse(InputMatrixCoeffs(g), phi_rad);
}

// B2(q) itself (for tests and the plant emulator): J^{-T} X1^T.
[[nodiscard]] inline Mat2 input_matrix(const RobotGeometry& g, double phi_rad) {
  const double inv_r = 1.0 / g.wheel_radius_m;
  const Mat2 x1 = (Mat2() << inv_r, g.half_track_m * inv_r, inv_r, -g.half_track_m * inv_r).finished();  // X1 of Eq. 48
  return output_jacobian(g, phi_rad).transpose().inverse() * x1.transpose();
}

}  // namespace wmr::control
