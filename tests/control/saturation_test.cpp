// Lemma 1 properties of the tanh saturation function (Definition 2), sampled over wide ranges.
#include "firmware/control/saturation.hpp"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace wmr::control {
namespace {

class SaturationTest : public ::testing::Test {
 protected:
  // Samples from -1e6 to 1e6: dense near the origin, geometric further out.
  static std::array<double, 81> samples() {
    std::array<double, 81> xs{};
    xs[40] = 0.0;
    for (int i = 1; i <= 40; ++i) {
      const double x = 1e-3 * std::pow(10.0, 9.0 * (i - 1) / 39.0);  // 1e-3 .. 1e6
      xs[static_cast<std::size_t>(40 + i)] = x;
      xs[static_cast<std::size_t>(40 - i)] = -x;
    }
    return xs;
  }
  // Numerical integral of s(k r) from 0 to xi (Simpson, 2000 panels).
  static double integral(const Saturation& s, double k, double xi) {
    const int n = 2000;
    const double h = xi / n;
    double acc = s.value(0.0) + s.value(k * xi);
    for (int i = 1; i < n; ++i) acc += (i % 2 ? 4.0 : 2.0) * s.value(k * h * i);
    return acc * h / 3.0;
  }
  const std::array<Saturation, 3> sats_{{{1.0, 1.0}, {24.0, 3.0}, {0.5, 0.2}}};
};

TEST_F(SaturationTest, DefinitionTwoSignAndBound) {
  // Definition 2: x s(x) > 0 for x != 0 and |s(x)| <= M.
  for (const auto& s : sats_) {
    for (double x : samples()) {
      EXPECT_LE(std::abs(s.value(x)), s.bound);
      if (x != 0.0) {
        EXPECT_GT(x * s.value(x), 0.0) << x;
      }
    }
  }
}

TEST_F(SaturationTest, ItemOneStrictlyIncreasing) {
  // (i) y [s(x + y) - s(x)] > 0 for y != 0 (tested where the difference is representable).
  const Saturation s{};
  for (double x : {-5.0, -1.0, 0.0, 0.3, 4.0}) {
    for (double y : {-3.0, -0.1, 1e-4, 0.5, 2.0}) EXPECT_GT(y * (s.value(x + y) - s.value(x)), 0.0);
  }
}

TEST_F(SaturationTest, ItemTwoSlopeVanishesAtInfinity) {
  // (ii) s'(xi) -> 0 as |xi| -> infinity.
  for (const auto& s : sats_) {
    EXPECT_LT(s.derivative(1e6), 1e-12);
    EXPECT_LT(s.derivative(-1e6), 1e-12);
  }
}

TEST_F(SaturationTest, ItemThreeSlopePositiveAndBounded) {
  // (iii) 0 < s'(xi) <= s'_M, with s'_M reached at the origin; also s' matches a finite difference.
  for (const auto& s : sats_) {
    EXPECT_DOUBLE_EQ(s.derivative(0.0), s.max_slope());
    for (double x : samples()) {
      EXPECT_LE(s.derivative(x), s.max_slope());
      if (std::abs(x) < 10.0 * s.bound / s.slope) {
        EXPECT_GT(s.derivative(x), 0.0);
        const double h = 1e-6;
        EXPECT_NEAR(s.derivative(x), (s.value(x + h) - s.value(x - h)) / (2 * h), 1e-6);
      }
    }
  }
}

TEST_F(SaturationTest, ItemsFourToSixIntegralBounds) {
  // (iv) s^2(k xi)/(2 k s'_M) <= int_0^xi s(k r) dr <= k s'_M xi^2 / 2; (v) positive; (vi) unbounded.
  for (const auto& s : sats_) {
    for (double k : {0.5, 2.0}) {
      for (double xi : {-50.0, -2.0, -0.1, 0.1, 1.0, 30.0}) {
        const double in = integral(s, k, xi);
        const double sv = s.value(k * xi);
        EXPECT_LE(sv * sv / (2.0 * k * s.max_slope()), in * (1 + 1e-9));
        EXPECT_LE(in, k * s.max_slope() * xi * xi / 2.0 * (1 + 1e-9));
        EXPECT_GT(in, 0.0);
      }
      EXPECT_GT(integral(s, k, 1e4), 0.9 * s.bound * 1e4);  // grows like M |xi|
    }
  }
}

TEST_F(SaturationTest, ItemSevenLipschitz) {
  // (vii) |s(k1 x + k2 y) - s(k2 y)| <= s'_M k1 |x| and |s(x) - s(x - y)| <= s'_M |y|.
  for (const auto& s : sats_) {
    for (double x : samples()) {
      for (double y : {-1e6, -3.0, 0.0, 0.7, 1e3}) {
        EXPECT_LE(std::abs(s.value(2.0 * x + 0.5 * y) - s.value(0.5 * y)),
                  s.max_slope() * 2.0 * std::abs(x) * (1 + 1e-12));
        EXPECT_LE(std::abs(s.value(x) - s.value(x - y)), s.max_slope() * std::abs(y) * (1 + 1e-12));
      }
    }
  }
}

TEST_F(SaturationTest, ItemsEightToTenLinearBounds) {
  // (viii) |s(k x)| <= s'_M k |x|; (ix) s^2(x) <= s'_M x s(x); (x) s^2(xi) <= s'_M^2 xi^2.
  for (const auto& s : sats_) {
    for (double x : samples()) {
      const double sv = s.value(x);
      EXPECT_LE(std::abs(s.value(3.0 * x)), s.max_slope() * 3.0 * std::abs(x) * (1 + 1e-12));
      EXPECT_LE(sv * sv, s.max_slope() * x * sv * (1 + 1e-12));
      EXPECT_LE(sv * sv, s.max_slope() * s.max_slope() * x * x * (1 + 1e-12));
    }
  }
}

TEST_F(SaturationTest, DerivativeFromValueEqualsDerivative) {
  // s'(x) recomputed from s(x) agrees with s'(x) (to rounding) wherever the slope is not negligible.
  for (const auto& s : sats_) {
    for (double x : samples()) {
      EXPECT_NEAR(s.derivative_from_value(s.value(x)), s.derivative(x), 1e-12 * s.max_slope()) << x;
    }
  }
}

TEST_F(SaturationTest, VectorFormsAreElementwise) {
  // s(eta) and s'(eta) act element by element.
  const Saturation s{2.0, 1.5};
  const Vec2 eta{-0.7, 40.0};
  EXPECT_DOUBLE_EQ(s.value(eta)(0), s.value(-0.7));
  EXPECT_DOUBLE_EQ(s.value(eta)(1), s.value(40.0));
  EXPECT_DOUBLE_EQ(s.derivative(eta)(0), s.derivative(-0.7));
  EXPECT_DOUBLE_EQ(s.derivative(eta)(1), s.derivative(40.0));
}

// tanh_inline() against the C library's tanh: bit for bit on glibc (its dbl-64 tanh is the same formula
// on the same expm1), within 2 ulp elsewhere. Sweeps every binade from 2^-1074 (subnormal) to 2^6 with
// 2^12 mantissas each (both signs), the branch points 1 and 22, +-0, +-inf and NaN.
TEST(TanhInline, MatchesLibmTanh) {
  auto check = [](double x) {
    const double want = std::tanh(x), got = tanh_inline(x);
    if (std::isnan(want)) {
      EXPECT_TRUE(std::isnan(got)) << x;
      return;
    }
#if defined(__GLIBC__)
    EXPECT_EQ(std::bit_cast<std::uint64_t>(got), std::bit_cast<std::uint64_t>(want)) << std::hexfloat << x;
#else
    EXPECT_LE(std::abs(got - want), 2.0 * (std::nextafter(std::abs(want), 2.0) - std::abs(want))) << x;
    EXPECT_EQ(std::signbit(got), std::signbit(want)) << x;
#endif
  };
  int count = 0;
  for (int e = -1074; e <= 6; ++e) {
    for (int m = 0; m < 4096; ++m) {
      const double x = std::ldexp(1.0 + m / 4096.0, e);
      check(x);
      check(-x);
      count += 2;
    }
  }
  const double specials[] = {0.0,
                             -0.0,
                             1.0,
                             -1.0,
                             std::nextafter(1.0, 0.0),
                             std::nextafter(1.0, 2.0),
                             22.0,
                             std::nextafter(22.0, 0.0),
                             -22.0,
                             0x1p-55,
                             std::nextafter(0x1p-55, 0.0),
                             std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::quiet_NaN()};
  for (double x : specials) check(x);
  EXPECT_TRUE(std::signbit(tanh_inline(-0.0)));
  EXPECT_GT(count, 4000000);
}

// PreparedSaturation::is_power_of_two() (from the bits) against its definition: frexp(m) = 0.5 and 1/m
// normal, for every power of two (subnormal ones included), their neighbours, and the special values.
TEST(PreparedSaturation, PowerOfTwoFromTheBits) {
  auto reference = [](double m) {
    if (!(m > 0.0) || !std::isfinite(m)) return false;
    int e = 0;
    return std::frexp(m, &e) == 0.5 && std::isnormal(1.0 / m);
  };
  int powers = 0;
  for (int e = -1074; e <= 1023; ++e) {
    const double p = std::ldexp(1.0, e);
    for (const double m : {p, std::nextafter(p, 0.0), std::nextafter(p, 2 * p), 3 * p, -p}) {
      EXPECT_EQ(PreparedSaturation::is_power_of_two(m), reference(m)) << std::hexfloat << m;
    }
    powers += PreparedSaturation::is_power_of_two(p) ? 1 : 0;
  }
  for (const double m : {0.0, -0.0, 1.5, 10.0, std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::max()}) {
    EXPECT_EQ(PreparedSaturation::is_power_of_two(m), reference(m)) << m;
  }
  EXPECT_TRUE(PreparedSaturation::is_power_of_two(1.0));
  EXPECT_TRUE(PreparedSaturation::is_power_of_two(0x1p-1023));   // subnormal, 1/m = 2^1023 normal
  EXPECT_FALSE(PreparedSaturation::is_power_of_two(0x1p-1024));  // 1/m = inf
  EXPECT_EQ(powers, 2046);  // 2^-1023 .. 2^1022 (2^1023's reciprocal 2^-1023 is subnormal)
}

}  // namespace
}  // namespace wmr::control
