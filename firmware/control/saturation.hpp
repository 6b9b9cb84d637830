// Saturation function of Definition 2 (strictly increasing, continuously differentiable, bounded by M),
// realised with tanh as in Section 4.2: s(x) = M tanh(k x / M), so |s| < M and s'(0) = k = s'_M.
// Lemma 1's properties (i)-(x) hold for it; tests/control/saturation_test.cpp checks them numerically.
#pragma once

#include <cmath>

#include "firmware/control/types.hpp"

namespace wmr::control {

struct Saturation {
  double bound = 1.0;  // M_i of Definition 2 (same unit as the output of s)
  double slope = 1.0;  // s'(0) = s'_iM of Lemma 1 (iii): the largest slope, reached at the origin

  // s(x) (Definition 2).
  [[nodiscard]] double value(double x) const { return bound * std::tanh(slope * x / bound); }

  // s'(x) = k (1 - tanh^2(k x / M)) (Lemma 1 (iii): 0 < s'(x) <= k).
  [[nodiscard]] double derivative(double x) const {
    const double th = std::tanh(slope * x / bound);
    return slope * (1.0 - th * th);
  }

  // s'(x) from an already computed s(x): k (1 - (s/M)^2). Saves a tanh where both are needed.
  [[nodiscard]] double derivative_from_value(double s_of_x) const {
    const double th = s_of_x / bound;
    return slope * (1.0 - th * th);
  }

  // s'_M of Lemma 1 (iii).
  [[nodiscard]] double max_slope() const { return slope; }

  // Vector form s(eta) = [s(eta_1), s(eta_2)]^T (notation of Section 2.1).
  [[nodiscard]] Vec2 value(const Vec2& eta) const { return Vec2{value(eta(0)), value(eta(1))}; }

  // Diagonal of s'(eta) from s(eta), elementwise (see derivative_from_value()).
  [[nodiscard]] Vec2 derivative_from_value(const Vec2& s_of_eta) const {
    return Vec2{derivative_from_value(s_of_eta(0)), derivative_from_value(s_of_eta(1))};
  }

  // Diagonal of s'(eta) = diag[s'(eta_1), s'(eta_2)] (notation of Section 2.1), as a vector.
  [[nodiscard]] Vec2 derivative(const Vec2& eta) const {
    return Vec2{derivative(eta(0)), derivative(eta(1))};
  }
};

}  // namespace wmr::control
