// WMR model (Eqs. 1-3, 8, 48-52): the reduced model's structural properties (Properties 3-5), the closed
// forms of Eqs. 50-51 against the general formulas of Eq. 8, the full and reduced models agreeing on y'',
// and energy dissipation without input.
#include "sim/wmr_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <numbers>

#include "firmware/control/lookahead_output.hpp"
#include "sim/plant.hpp"

namespace wmr::sim {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(WmrModel, DerivedMassAndInertia) {  // m = mc + 2 mw, I = Ic + 2 Im + mc d^2 + 2 mw b^2 (Section 4.1)
  const PlantParams p;
  EXPECT_DOUBLE_EQ(p.total_mass_kg(), 10.4);
  EXPECT_NEAR(p.total_inertia_kgm2(), 3.0 + 0.012 + 10.0 * 0.0025 + 0.4 * 0.09, 1e-12);
}

TEST(WmrModel, Property3M2SymmetricPositiveDefinite) {  // M2 SPD with bounds independent of the heading
  const PlantParams p;
  double lo = 1e300, hi = 0.0;
  for (int i = 0; i <= 720; ++i) {
    const double phi = -2.0 * kPi + i * (4.0 * kPi / 720.0);
    const Mat2 m2 = m2_matrix(p, phi);
    ASSERT_NEAR((m2 - m2.transpose()).norm(), 0.0, 1e-12 * m2.norm());
    const Eigen::SelfAdjointEigenSolver<Mat2> es(m2);
    ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "phi " << phi;
    lo = std::min(lo, es.eigenvalues().minCoeff());
    hi = std::max(hi, es.eigenvalues().maxCoeff());
  }
  // The eigenvalues of K^-1 J^-T M1 J^-1 are m/ka1 and I/(L^2 ka1) for every heading.
  const double a = p.total_mass_kg() / p.ka1_Nm_per_V;
  const double b = p.total_inertia_kgm2() / (p.lookahead_m * p.lookahead_m * p.ka1_Nm_per_V);
  EXPECT_NEAR(lo, std::min(a, b), 1e-9);
  EXPECT_NEAR(hi, std::max(a, b), 1e-9);
}

TEST(WmrModel, Eq50MatchesGeneralFormula) {  // the closed form of Eq. 50 is Ka1^-1 J^-T M1 J^-1
  const PlantParams p;
  for (double phi = -3.5; phi < 3.5; phi += 0.1) {
    EXPECT_LT((m2_matrix(p, phi) - m2_eq50(p, phi)).norm(), 1e-10) << phi;
  }
}

TEST(WmrModel, Eq51MatchesGeneralFormula) {  // Eq. 51 is Eq. 8's C2 with C1 of Eq. 48 (same sign convention)
  const PlantParams p;
  for (double phi = -3.5; phi < 3.5; phi += 0.25) {
    for (const Vec2& yd : {Vec2{0.3, -0.2}, Vec2{-1.0, 2.0}, Vec2{0.0, 0.5}}) {
      const double phi_dot = (jacobian(p, phi).inverse() * yd)(1);
      EXPECT_LT((c2_matrix(p, phi, yd) - c2_eq51(p, phi, phi_dot)).norm(), 1e-9) << phi;
    }
  }
}

TEST(WmrModel, B2MatchesControlCore) {  // the plant's B2 = J^-T B1 is what the controller inverts
  const PlantParams p;
  const control::RobotGeometry g = p.geometry();
  for (double phi = -3.0; phi < 3.0; phi += 0.3) {
    EXPECT_LT((b2_matrix(p, phi) - control::input_matrix(g, phi)).norm(), 1e-12);
    EXPECT_LT((b2_matrix(p, phi) * control::input_matrix_inverse(g, phi) - Mat2::Identity()).norm(), 1e-12);
  }
}

TEST(WmrModel, Property4SkewSymmetry) {  // x^T (M2' - 2 C2) x = 0 with M2' by central differences
  const PlantParams p;
  constexpr double kH = 1e-6;
  for (double phi = -3.1; phi < 3.1; phi += 0.2) {
    for (const Vec2& yd : {Vec2{0.5, -0.3}, Vec2{-2.0, 1.0}, Vec2{0.1, 0.7}}) {
      const double phi_dot = (jacobian(p, phi).inverse() * yd)(1);
      const Mat2 m2_dot = (m2_matrix(p, phi + kH) - m2_matrix(p, phi - kH)) / (2.0 * kH) * phi_dot;
      const Mat2 n = m2_dot - 2.0 * c2_matrix(p, phi, yd);
      for (const Vec2& x : {Vec2{1.0, 0.0}, Vec2{0.0, 1.0}, Vec2{0.6, -0.8}, Vec2{-3.0, 2.0}}) {
        const double scale = x.squaredNorm() * (m2_dot.norm() + 2.0 * c2_matrix(p, phi, yd).norm());
        EXPECT_LT(std::abs(x.dot(n * x)), 1e-6 * scale) << "phi " << phi;
      }
      // Skew symmetry as a matrix statement too (the symmetric part vanishes).
      EXPECT_LT((n + n.transpose()).norm(), 1e-6 * n.norm());
    }
  }
}

TEST(WmrModel, Property4FailsForAWrongC2) {  // the check above can fail: dropping the M1 J^-1 J' term breaks it
  const PlantParams p;
  const double phi = 0.7;
  const Vec2 yd{0.5, -0.3};
  const Mat2 j_inv = jacobian(p, phi).inverse();
  const double phi_dot = (j_inv * yd)(1);
  const Mat2 wrong_c2 = (j_inv.transpose() * c1_matrix(p, phi_dot) * j_inv) / p.ka1_Nm_per_V;
  const Mat2 m2_dot = (m2_matrix(p, phi + 1e-6) - m2_matrix(p, phi - 1e-6)) / 2e-6 * phi_dot;
  const Mat2 n = m2_dot - 2.0 * wrong_c2;
  EXPECT_GT((n + n.transpose()).norm(), 1e-3 * n.norm());
}

// Property 5 claims C2(q, x1) x2 = C2(q, x2) x1. With Eq. 51, C2(q, y') = phi'(y') K(phi) where phi' is
// the angular velocity that y' implies, so the identity would need phi'(x1) K x2 = phi'(x2) K x1 for
// all x1, x2, which is false: x1 = a pure translation along the heading (phi' = 0) gives 0 on the left
// and a non-zero vector on the right. The paper's Eq. 16 uses Property 5; the simulation (and the
// controller, which is model-free) do not depend on it. This test records the counterexample.
TEST(WmrModel, Property5DoesNotHoldForEq51) {
  const PlantParams p;
  for (double phi = -3.0; phi < 3.0; phi += 0.5) {
    const Vec2 x1{std::cos(phi), std::sin(phi)};   // y' of a straight drive: phi' = 0
    const Vec2 x2{-std::sin(phi), std::cos(phi)};  // y' of a pure rotation about P_0: phi' = 1/L
    const Vec2 lhs = c2_matrix(p, phi, x1) * x2;
    const Vec2 rhs = c2_matrix(p, phi, x2) * x1;
    EXPECT_LT(lhs.norm(), 1e-12);
    EXPECT_GT(rhs.norm(), 1.0) << "phi " << phi;  // (I/L^2 + mc d / L) / (L ka1): about 6e2
  }
}

TEST(WmrModel, Property5HoldsForParallelVectors) {  // what does hold: C2 is linear in its y' argument
  const PlantParams p;
  const double phi = 1.1;
  const Vec2 x{0.4, -0.9};
  const Vec2 a = c2_matrix(p, phi, 2.5 * x) * x;
  const Vec2 b = c2_matrix(p, phi, x) * (2.5 * x);
  EXPECT_LT((a - b).norm(), 1e-10 * (1.0 + a.norm()));
  EXPECT_LT((c2_matrix(p, phi, 3.0 * x) - 3.0 * c2_matrix(p, phi, x)).norm(), 1e-9);
}

TEST(WmrModel, Property7X2PositiveDefinite) {  // X2 is SPD for every heading (back-EMF plus viscous friction)
  const PlantParams p;
  for (double phi = -3.2; phi < 3.2; phi += 0.1) {
    const Mat2 x2 = x2_matrix(p, phi);
    const Eigen::SelfAdjointEigenSolver<Mat2> es(0.5 * (x2 + x2.transpose()));
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
    EXPECT_LT((x2 - x2.transpose()).norm(), 1e-9 * x2.norm());
  }
}

TEST(WmrModel, FullAndReducedModelsAgree) {  // y'' = J v' + J' v from Eqs. 1-3 equals Eq. 8's y''
  const PlantParams p;
  const ModelOptions o;
  for (double phi = -3.0; phi < 3.0; phi += 0.37) {
    for (const Vec2& v : {Vec2{0.4, -0.3}, Vec2{-1.2, 0.8}, Vec2{0.05, 0.01}}) {
      const Vec2 u{7.5, -12.0};
      const double t = 13.7;
      Vec5 x;
      x << 1.0, 2.0, phi, v(0), v(1);
      const Vec5 dx = full_model_rate(p, o, t, x, u);
      const Vec2 v_dot{dx(3), dx(4)};
      const Vec2 ydd_full = jacobian(p, phi) * v_dot + jacobian_rate(p, phi, v(1)) * v;
      const Vec2 y_dot = jacobian(p, phi) * v;
      const Vec2 ydd_red = reduced_model_accel(p, o, t, phi, y_dot, u);
      EXPECT_LT((ydd_full - ydd_red).norm(), 1e-9 * (1.0 + ydd_full.norm())) << "phi " << phi;
    }
  }
}

TEST(WmrModel, KinematicsEq1) {  // q' = S(q) v: nonholonomic (no sideways velocity)
  const PlantParams p;
  Vec5 x;
  x << 0.0, 0.0, 0.6, 1.5, -0.4;
  const Vec5 dx = full_model_rate(p, ModelOptions{}, 0.0, x, Vec2::Zero());
  EXPECT_DOUBLE_EQ(dx(0), std::cos(0.6) * 1.5);
  EXPECT_DOUBLE_EQ(dx(1), std::sin(0.6) * 1.5);
  EXPECT_DOUBLE_EQ(dx(2), -0.4);
  EXPECT_NEAR(dx(1) * std::cos(0.6) - dx(0) * std::sin(0.6), 0.0, 1e-15);
}

TEST(WmrModel, MotorEq3AndWheelOrder) {  // tau_a = Ka1 u - Ka2 X1 v; a right-wheel voltage turns left (phi' > 0)
  const PlantParams p;
  const Vec2 tau = actuator_torque(p, Vec2{10.0, 0.0}, Vec2::Zero());
  EXPECT_DOUBLE_EQ(tau(0), 19.2);
  EXPECT_DOUBLE_EQ(tau(1), 0.0);
  // Back-EMF: wheel speeds X1 v = [(v1 + b v2)/r, (v1 - b v2)/r].
  const Vec2 tb = actuator_torque(p, Vec2::Zero(), Vec2{1.0, 1.0});
  EXPECT_NEAR(tb(0), -1.84 * 13.0, 1e-12);
  EXPECT_NEAR(tb(1), -1.84 * 7.0, 1e-12);
  ModelOptions o;
  o.friction = false;
  o.disturbance = false;
  Vec5 x = Vec5::Zero();
  const Vec5 dx = full_model_rate(p, o, 0.0, x, Vec2{10.0, 0.0});
  EXPECT_GT(dx(3), 0.0);
  EXPECT_GT(dx(4), 0.0);
}

TEST(WmrModel, UncertaintyEq52) {  // tau_d1 = 0.8 v + 0.5 sgn(v) + 10 sin(0.05 t) on both components
  const PlantParams p;
  const Vec2 t = uncertainty_torque(p, ModelOptions{}, 10.0, Vec2{2.0, -1.0});
  const double d = 10.0 * std::sin(0.5);
  EXPECT_NEAR(t(0), 1.6 + 0.5 + d, 1e-12);
  EXPECT_NEAR(t(1), -0.8 - 0.5 + d, 1e-12);
  ModelOptions off;
  off.friction = false;
  off.disturbance = false;
  EXPECT_EQ(uncertainty_torque(p, off, 10.0, Vec2{2.0, -1.0}), Vec2::Zero());
}

// Integrates from a moving start with u = 0 and no disturbance: the energy must never increase.
void check_energy_never_increases(const PlantParams& p, const ModelOptions& o, double v_floor) {
  Vec5 x;
  x << 0.0, 0.0, 0.3, 1.5, 2.0;
  double e_prev = kinetic_energy_J(p, Vec2{x(3), x(4)});
  const double e0 = e_prev;
  for (int k = 0; k < 5000; ++k) {
    x = integrate_step(p, o, Integrator::kRk4, k * 1e-3, x, Vec2::Zero(), 1e-3);
    const Vec2 v{x(3), x(4)};
    const double e = kinetic_energy_J(p, v);
    if (v.cwiseAbs().maxCoeff() > v_floor) {
      ASSERT_LE(e, e_prev * (1.0 + 1e-12)) << "step " << k;
    }
    ASSERT_LE(e, e0);
    e_prev = e;
  }
  EXPECT_LT(e_prev, 1e-6 * e0);  // and it does dissipate (back-EMF pole ~ 10-35 1/s)
}

TEST(WmrModel, EnergyNeverIncreasesBackEmfOnly) {  // no input, no disturbance, no friction: back-EMF dissipates
  PlantParams p;
  ModelOptions o;
  o.friction = false;
  o.disturbance = false;
  check_energy_never_increases(p, o, 0.0);
}

TEST(WmrModel, EnergyNeverIncreasesWithViscousFriction) {  // D1 only
  PlantParams p;
  p.coulomb_friction = 0.0;
  ModelOptions o;
  o.disturbance = false;
  check_energy_never_increases(p, o, 0.0);
}

TEST(WmrModel, EnergyNeverIncreasesWithCoulombFriction) {  // D2 sgn(v): monotone until v chatters near 0
  PlantParams p;
  ModelOptions o;
  o.disturbance = false;
  check_energy_never_increases(p, o, 1e-3);
}

}  // namespace
}  // namespace wmr::sim
