// The look-ahead output model (Eq. 49): J(q) against finite differences of h(q) along S(q) v, and the
// closed-form B2^{-1} against B2.
#include "firmware/control/lookahead_output.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace wmr::control {
namespace {

class LookaheadOutputTest : public ::testing::Test {
 protected:
  RobotGeometry geo_{};
};

TEST_F(LookaheadOutputTest, OutputIsPointAheadOnBodyAxis) {
  // h(q) is at distance L from P0 along the heading.
  const Vec2 y = lookahead_point(geo_, 1.0, 2.0, std::numbers::pi / 2);
  EXPECT_NEAR(y(0), 1.0, 1e-15);
  EXPECT_NEAR(y(1), 2.0 + geo_.lookahead_m, 1e-15);
}

TEST_F(LookaheadOutputTest, JacobianMatchesFiniteDifferences) {
  // y' = J(q) v (Eq. 7): move q along S(q) v for a tiny time and compare.
  for (int i = 0; i < 64; ++i) {
    const double phi = -4.0 + 0.13 * i;
    const Vec2 v{0.3 - 0.01 * i, 0.7 - 0.02 * i};  // [m/s, rad/s]
    const double h = 1e-6;
    const auto h_at = [&](double t) {
      // exact flow of q' = S(q) v to second order is enough for a central difference
      const double ph = phi + v(1) * t;
      const double x0 = 3.0 + v(0) * t * std::cos(phi + 0.5 * v(1) * t);
      const double y0 = -1.0 + v(0) * t * std::sin(phi + 0.5 * v(1) * t);
      return lookahead_point(geo_, x0, y0, ph);
    };
    const Vec2 fd = (h_at(h) - h_at(-h)) / (2 * h);
    const Vec2 jv = output_jacobian(geo_, phi) * v;
    EXPECT_NEAR(fd(0), jv(0), 1e-8);
    EXPECT_NEAR(fd(1), jv(1), 1e-8);
  }
}

TEST_F(LookaheadOutputTest, JacobianDeterminantIsLookahead) {
  // det J = L for every heading: J is invertible, as Section 4.1 requires.
  for (int i = 0; i < 100; ++i) EXPECT_NEAR(output_jacobian(geo_, 0.1 * i - 5).determinant(), geo_.lookahead_m, 1e-14);
}

TEST_F(LookaheadOutputTest, InverseInputMatrixTimesInputMatrixIsIdentity) {
  // B2^{-1} B2 = I over many headings (closed form against the definition B2 = J^{-T} X1^T).
  for (int i = 0; i < 360; ++i) {
    const double phi = -2 * std::numbers::pi + i * (4 * std::numbers::pi / 360);
    const Mat2 p = input_matrix_inverse(geo_, phi) * input_matrix(geo_, phi);
    EXPECT_TRUE(p.isApprox(Mat2::Identity(), 1e-12)) << "phi = " << phi << "\n" << p;
  }
}

TEST_F(LookaheadOutputTest, EqualVoltagesDriveStraightAhead) {
  // Wheel order [right, left]: a command straight ahead along the heading gives equal wheel voltages.
  const double phi = 0.4;
  const Vec2 ahead{std::cos(phi), std::sin(phi)};
  const Vec2 u = input_matrix_inverse(geo_, phi) * ahead;
  EXPECT_NEAR(u(0), u(1), 1e-15);
  EXPECT_GT(u(0), 0.0);
}

}  // namespace
}  // namespace wmr::control
