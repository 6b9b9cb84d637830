// Plant: driver saturation, zero-order hold over advance(), RK4 convergence order ~4 (Euler ~1),
// localisation noise (statistics, seed determinism), the mismatch option.
#include "sim/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace wmr::sim {
namespace {

TEST(Plant, DriverSaturation) {  // |u_as| <= 24 V, NaN/Inf commands give 0 V
  const Plant plant(PlantParams{}, PlantOptions{}, Vec3::Zero());
  EXPECT_EQ(plant.saturate(Vec2{30.0, -100.0}), Vec2(24.0, -24.0));
  EXPECT_EQ(plant.saturate(Vec2{12.5, -3.0}), Vec2(12.5, -3.0));
  EXPECT_EQ(plant.saturate(Vec2{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}),
            Vec2(0.0, 0.0));
}

TEST(Plant, AdvanceAppliesSaturatedVoltageAndTime) {  // advance returns u_as and moves time by dt
  PlantOptions o;
  o.model.disturbance = false;  // d(t) would also turn the robot
  Plant plant(PlantParams{}, o, Vec3{1.0, 2.0, 0.0});
  const Vec2 u = plant.advance(0.02, Vec2{50.0, 50.0});
  EXPECT_EQ(u, Vec2(24.0, 24.0));
  EXPECT_EQ(plant.applied_voltage_V(), Vec2(24.0, 24.0));
  EXPECT_NEAR(plant.state().t_s, 0.02, 1e-15);
  EXPECT_GT(plant.state().v(0), 0.0);  // equal voltages drive it forward
  EXPECT_EQ(plant.state().q(2), 0.0);  // equal voltages, no disturbance: no turn at all
}

TEST(Plant, SaturatedAndUnsaturatedCommandsGiveTheSameMotion) {  // the plant only sees u_as
  Plant a(PlantParams{}, PlantOptions{}, Vec3::Zero());
  Plant b(PlantParams{}, PlantOptions{}, Vec3::Zero());
  for (int k = 0; k < 50; ++k) {
    a.advance(0.02, Vec2{1000.0, -40.0});
    b.advance(0.02, Vec2{24.0, -24.0});
  }
  EXPECT_EQ(a.state().q, b.state().q);
  EXPECT_EQ(a.state().v, b.state().v);
}

TEST(Plant, SteadyStateSpeedFromMotorConstants) {  // at 24 V both wheels, v1 -> r ka1 u / (ka2 + friction share)
  PlantParams p;
  PlantOptions o;
  o.model.friction = false;
  o.model.disturbance = false;
  Plant plant(p, o, Vec3::Zero());
  for (int k = 0; k < 250; ++k) plant.advance(0.02, Vec2{24.0, 24.0});
  // Force balance: (2/r)(ka1 u - ka2 v1 / r) = 0  =>  v1 = r ka1 u / ka2.
  EXPECT_NEAR(plant.state().v(0), 0.1 * 1.92 * 24.0 / 1.84, 1e-6);
}

// Final state after 1 s from a moving start under constant voltages, with step h (smooth problem:
// Coulomb friction off, the disturbance d(t) on).
Vec5 run_fixed_step(Integrator method, double h) {
  const PlantParams p;
  ModelOptions o;
  o.friction = false;
  Vec5 x;
  x << 0.0, 0.0, 0.4, 0.5, -0.6;
  const int n = static_cast<int>(std::lround(1.0 / h));
  for (int i = 0; i < n; ++i) x = integrate_step(p, o, method, i * h, x, Vec2{10.0, 4.0}, h);
  return x;
}

double observed_order(Integrator method, double h) {
  const Vec5 a = run_fixed_step(method, h);
  const Vec5 b = run_fixed_step(method, h / 2.0);
  const Vec5 c = run_fixed_step(method, h / 4.0);
  return std::log2((a - b).norm() / (b - c).norm());
}

TEST(Plant, Rk4ConvergenceOrder) {  // halving the step divides the error by ~16
  const double order = observed_order(Integrator::kRk4, 0.01);
  EXPECT_GT(order, 3.7);
  EXPECT_LT(order, 4.3);
}

TEST(Plant, EulerConvergenceOrder) {  // and by ~2 for forward Euler
  const double order = observed_order(Integrator::kEuler, 0.002);
  EXPECT_GT(order, 0.9);
  EXPECT_LT(order, 1.1);
}

TEST(Plant, SubStepsEqualManualSteps) {  // advance(dt) = ceil(dt/step) RK4 steps under the held command
  PlantOptions o;
  o.step_s = 1e-3;
  Plant plant(PlantParams{}, o, Vec3{0.0, 0.0, 0.2});
  plant.advance(0.02, Vec2{5.0, 3.0});
  Vec5 x;
  x << 0.0, 0.0, 0.2, 0.0, 0.0;
  for (int i = 0; i < 20; ++i)
    x = integrate_step(PlantParams{}, ModelOptions{}, Integrator::kRk4, i * 1e-3, x, Vec2{5.0, 3.0}, 1e-3);
  EXPECT_LT((x.head<3>() - plant.state().q).norm(), 1e-15);
  EXPECT_LT((x.tail<2>() - plant.state().v).norm(), 1e-15);
}

TEST(Plant, ChunkedAdvanceMatchesOneAdvance) {  // a node may advance in 1 ms pieces: same trajectory
  Plant a(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.3});
  Plant b(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.3});
  for (int k = 0; k < 100; ++k) {
    const Vec2 u{20.0 * std::sin(0.1 * k), 10.0};
    a.advance(0.02, u);
    for (int i = 0; i < 20; ++i) b.advance(0.001, u);
  }
  EXPECT_LT((a.state().q - b.state().q).norm(), 1e-9);
  EXPECT_LT((a.state().v - b.state().v).norm(), 1e-9);
  EXPECT_NEAR(a.state().t_s, b.state().t_s, 1e-12);
}

TEST(Plant, NoiselessMeasurementIsTheOutput) {  // sigma = 0: y = h(q) exactly, heading exact
  PlantParams p;
  p.noise_sigma_m = 0.0;
  Plant plant(p, PlantOptions{}, Vec3{3.0, -2.0, 0.5});
  const control::Measurement m = plant.measure();
  EXPECT_EQ(m.y_m, plant.output());
  EXPECT_NEAR(m.y_m(0), 3.0 + 0.15 * std::cos(0.5), 1e-15);
  EXPECT_EQ(m.phi_rad, 0.5);
}

TEST(Plant, MeasurementNoiseStatistics) {  // y - h(q) ~ N(0, sigma^2) per axis, independent axes
  PlantParams p;
  p.noise_sigma_m = 1e-3;
  Plant plant(p, PlantOptions{}, Vec3{1.0, 1.0, 0.0});
  constexpr int kN = 50000;
  Vec2 s1 = Vec2::Zero(), s2 = Vec2::Zero();
  double cross = 0.0;
  for (int i = 0; i < kN; ++i) {
    const Vec2 n = plant.measure().y_m - plant.output();
    s1 += n;
    s2 += n.cwiseAbs2();
    cross += n(0) * n(1);
  }
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(s1(j) / kN, 0.0, 3e-5);
    EXPECT_NEAR(std::sqrt(s2(j) / kN), 1e-3, 2e-5);
  }
  EXPECT_NEAR(cross / kN, 0.0, 2e-8);
}

TEST(Plant, SameSeedSameNoise) {  // localisation noise is a function of the seed only
  PlantOptions o;
  o.seed = 99;
  Plant a(PlantParams{}, o, Vec3::Zero());
  Plant b(PlantParams{}, o, Vec3::Zero());
  o.seed = 100;
  Plant c(PlantParams{}, o, Vec3::Zero());
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const auto ma = a.measure();
    ASSERT_EQ(ma.y_m, b.measure().y_m);
    differs = differs || ma.y_m != c.measure().y_m;
  }
  EXPECT_TRUE(differs);
}

TEST(Plant, HeadingNoiseOptional) {  // heading noise only when its sigma is set
  PlantParams p;
  p.heading_noise_sigma_rad = 0.01;
  Plant plant(p, PlantOptions{}, Vec3{0.0, 0.0, 1.0});
  double s2 = 0.0;
  for (int i = 0; i < 10000; ++i) s2 += std::pow(plant.measure().phi_rad - 1.0, 2);
  EXPECT_NEAR(std::sqrt(s2 / 10000.0), 0.01, 5e-4);
}

TEST(Plant, MismatchScalesDynamicsNotGeometry) {  // +20 %: masses, inertias, motor constants, friction
  const PlantParams p;
  const PlantParams q = with_mismatch(p, 20.0);
  EXPECT_NEAR(q.platform_mass_kg, 12.0, 1e-12);
  EXPECT_NEAR(q.wheel_mass_kg, 0.24, 1e-12);
  EXPECT_NEAR(q.platform_inertia_kgm2, 3.6, 1e-12);
  EXPECT_NEAR(q.wheel_inertia_kgm2, 0.0072, 1e-12);
  EXPECT_NEAR(q.ka1_Nm_per_V, 2.304, 1e-12);
  EXPECT_NEAR(q.ka2_Nms_per_rad, 2.208, 1e-12);
  EXPECT_NEAR(q.viscous_friction, 0.96, 1e-12);
  EXPECT_NEAR(q.coulomb_friction, 0.6, 1e-12);
  EXPECT_EQ(q.wheel_radius_m, p.wheel_radius_m);
  EXPECT_EQ(q.half_track_m, p.half_track_m);
  EXPECT_EQ(q.lookahead_m, p.lookahead_m);
  EXPECT_EQ(q.u_max_V, p.u_max_V);
}

}  // namespace
}  // namespace wmr::sim
