// Fixed-size linear-algebra types of the control core. Every size is known at compile time, so Eigen
// never allocates (the firmware is built with EIGEN_NO_MALLOC, which turns any allocation into an abort).
#pragma once

#include <cmath>  // sincos (glibc, GNU extension)

#include <Eigen/Core>
#include <Eigen/LU>  // 2x2 inverse/determinant (closed form in Eigen, no allocation)

namespace wmr::control {

inline constexpr int kOutputs = 2;     // n - m: two outputs (look-ahead point x, y), two wheel voltages
inline constexpr int kBoundTerms = 4;  // terms of the bounding function G = [1, |yr'|, |yr'|^2, |yr''|] (Eq. 16)

using Vec2 = Eigen::Matrix<double, kOutputs, 1>;
using Mat2 = Eigen::Matrix<double, kOutputs, kOutputs>;
using Vec4 = Eigen::Matrix<double, kBoundTerms, 1>;
using Vec3 = Eigen::Matrix<double, 3, 1>;  // generalized coordinates q = [x0_m, y0_m, phi_rad]

// True when every element is finite (no NaN, no Inf).
template <typename Derived>
[[nodiscard]] inline bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

// sin(x) and cos(x) from one libm call. GCC merges a sin(x) and a cos(x) into sincos() by itself in
// small functions but not always in large ones; glibc's sincos() returns exactly sin(x) and cos(x).
// GCC's __builtin_sincos is a call to glibc's sincos(); clang (the fuzz build) has no such builtin and
// calls the same glibc function directly (a GNU extension, declared by <cmath> with _GNU_SOURCE).
inline void sin_cos(double x_rad, double& sin_x, double& cos_x) {
#if defined(__clang__)
  ::sincos(x_rad, &sin_x, &cos_x);
#else
  __builtin_sincos(x_rad, &sin_x, &cos_x);
#endif
}

// True when every coefficient of every 2-vector (or 2-block) is finite, in a few packed operations:
// x - x is 0 for a finite x and NaN for +-inf or NaN, and a sum of those is NaN as soon as one is.
template <typename... Vs>
[[nodiscard]] [[gnu::always_inline]] inline bool all_finite_2(const Vs&... v) {
  // NOLINTNEXTLINE(misc-redundant-expression): v - v is the probe (0 or NaN), see above
  const Vec2 probe = ((v - v) + ...);
  return probe(0) + probe(1) == 0.0;
}

}  // namespace wmr::control
