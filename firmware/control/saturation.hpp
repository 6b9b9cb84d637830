// Saturation function of Definition 2 (strictly increasing, continuously differentiable, bounded by M),
// realised with tanh as in Section 4.2: s(x) = M tanh(k x / M), so |s| < M and s'(0) = k = s'_M.
// Lemma 1's properties (i)-(x) hold for it; tests/control/saturation_test.cpp checks them numerically.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

#include "firmware/control/types.hpp"

namespace wmr::control {

// tanh(x) inline, by the algorithm of fdlibm's tanh, which glibc's dbl-64 tanh (x86_64 and aarch64) is:
//   |x| >= 1: 1 - 2 / (expm1(2|x|) + 2),   |x| < 1: -t / (t + 2) with t = expm1(-2|x|),   sign of x.
// The same operations on the same expm1 give glibc's tanh bit for bit (saturation_test.cpp checks a sweep
// against std::tanh), without the call into libm's tanh wrapper: the control step evaluates eight tanh.
// glibc returns x itself for |x| < 2^-55 (+-0 and subnormals included); the formula gives the same there
// (expm1(-2a) = -2a exactly, 2 - 2a rounds to 2, 2a / 2 = a). For |x| >= 22 (inf included) glibc returns
// +-(1 - tiny) = +-1 (and +-1 for +-inf), as here without the call (the robust term of Eq. 17 is often that
// large); only NaN goes to std::tanh. With another libm the result is still a faithful tanh.
[[nodiscard]] [[gnu::always_inline]] inline double tanh_inline(double x) {
  constexpr double kTanhLarge = 22.0;  // from here on tanh(x) = +-1 in double
  const double ax = std::fabs(x);
  if (!(ax < kTanhLarge)) return ax >= kTanhLarge ? std::copysign(1.0, x) : std::tanh(x);
  double z = 0.0;  // tanh(|x|) >= 0
  if (ax >= 1.0) {
    const double t = std::expm1(2.0 * ax);
    z = 1.0 - 2.0 / (t + 2.0);
  } else {
    const double t = std::expm1(-2.0 * ax);
    z = -t / (t + 2.0);
  }
  return std::copysign(z, x);  // z >= 0, so this is glibc's (x >= 0 ? z : -z), and -0 for x = -0
}

struct Saturation {
  double bound = 1.0;  // M_i of Definition 2 (same unit as the output of s)
  double slope = 1.0;  // s'(0) = s'_iM of Lemma 1 (iii): the largest slope, reached at the origin

  // s(x) (Definition 2).
  [[nodiscard]] double value(double x) const { return bound * tanh_inline(slope * x / bound); }

  // s'(x) = k (1 - tanh^2(k x / M)) (Lemma 1 (iii): 0 < s'(x) <= k).
  [[nodiscard]] double derivative(double x) const {
    const double th = tanh_inline(slope * x / bound);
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
  [[nodiscard]] Vec2 derivative(const Vec2& eta) const { return Vec2{derivative(eta(0)), derivative(eta(1))}; }
};

// s(x) = tanh(x): Saturation{1, 1} without the multiplications and divisions by 1 (each of them is exact,
// so the values are the same bit for bit). The control step uses it when PreparedSaturation::unit().
struct UnitSaturation {
  [[nodiscard]] static double value(double x) { return tanh_inline(x); }
  [[nodiscard]] static double derivative_from_value(double s_of_x) { return 1.0 - s_of_x * s_of_x; }
  [[nodiscard]] static Vec2 value(const Vec2& eta) { return Vec2{value(eta(0)), value(eta(1))}; }
  [[nodiscard]] static Vec2 derivative_from_value(const Vec2& s_of_eta) {
    return Vec2{derivative_from_value(s_of_eta(0)), derivative_from_value(s_of_eta(1))};
  }
};

// The same s(.) with its per-configuration constant precomputed, for the control step (built once per
// configuration, see SofbcPrepared). Bit-identical to Saturation: the divisions by M become
// multiplications by 1/M only when M is a power of two, because then 1/M is exact and x * (1/M) and
// x / M are the correctly rounded values of the same real number (the paper's M = 1 is such a case);
// for any other M it divides, exactly as Saturation does.
class PreparedSaturation {
 public:
  explicit PreparedSaturation(const Saturation& s)
      : bound_(s.bound), slope_(s.slope), inv_bound_(1.0 / s.bound), exact_inverse_(is_power_of_two(s.bound)) {}

  // s(x) = M tanh(k x / M), as Saturation::value().
  [[nodiscard]] double value(double x) const { return bound_ * tanh_inline(over_bound(slope_ * x)); }
  // k (1 - (s/M)^2), as Saturation::derivative_from_value().
  [[nodiscard]] double derivative_from_value(double s_of_x) const {
    const double th = over_bound(s_of_x);
    return slope_ * (1.0 - th * th);
  }
  [[nodiscard]] Vec2 value(const Vec2& eta) const { return Vec2{value(eta(0)), value(eta(1))}; }
  [[nodiscard]] Vec2 derivative_from_value(const Vec2& s_of_eta) const {
    return Vec2{derivative_from_value(s_of_eta(0)), derivative_from_value(s_of_eta(1))};
  }
  [[nodiscard]] bool exact_inverse() const { return exact_inverse_; }
  // M = 1 and k = 1 (Section 4.2's s = tanh): then UnitSaturation gives the same values bit for bit.
  [[nodiscard]] bool unit() const { return bound_ == 1.0 && slope_ == 1.0; }

  // True for M = 2^e whose reciprocal 2^-e is a normal double (so 1/M is exact). From the bits, without a
  // libm call (sofbc_step(SofbcConfig) prepares per call): a normal power of two has no mantissa bits, a
  // subnormal one exactly one.
  [[nodiscard]] static bool is_power_of_two(double m) {
    if (!(m > 0.0) || !std::isfinite(m)) return false;
    constexpr std::uint64_t kMantissa = (std::uint64_t{1} << 52) - 1;
    const std::uint64_t bits = std::bit_cast<std::uint64_t>(m);
    const std::uint64_t mantissa = bits & kMantissa;
    const bool power = (bits & ~kMantissa) != 0 ? mantissa == 0 : std::has_single_bit(mantissa);
    return power && std::isnormal(1.0 / m);
  }

 private:
  [[nodiscard]] double over_bound(double x) const { return exact_inverse_ ? x * inv_bound_ : x / bound_; }

  double bound_;
  double slope_;
  double inv_bound_;    // 1/M (used only when exact)
  bool exact_inverse_;  // M is a power of two
};

}  // namespace wmr::control
