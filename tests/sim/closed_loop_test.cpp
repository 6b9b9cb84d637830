// Closed loop: same seed -> byte-identical logs, wire quantisation (steps, clamps, wrap) and its small
// effect, metrics conventions (Eqs. 57-58 vs Table III), controller errors send 0 V.
#include "sim/closed_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>

#include "sim/scenario.hpp"

namespace wmr::sim {
namespace {

ClosedLoopResult run(const std::string& scenario, std::uint64_t seed, double tf, bool wire = false,
                     control::ControllerKind kind = control::ControllerKind::kSofbc) {
  const Scenario s = *find_scenario(scenario);
  PlantOptions o;
  o.seed = seed;
  Plant plant(PlantParams{}, o, s.initial_pose);
  control::TrackingController c(scenario_controller(s, kind, 1.0));
  ClosedLoopOptions lo;
  lo.tf_s = tf;
  lo.wire_quantisation = wire;
  return run_closed_loop(plant, c, lo);
}

TEST(ClosedLoop, SameSeedIdenticalLogBytes) {  // determinism: a run is a function of its inputs
  const std::string a = format_log_csv(run("s1", 7, 20.0).rows);
  const std::string b = format_log_csv(run("s1", 7, 20.0).rows);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, format_log_csv(run("s1", 8, 20.0).rows));  // and the seed matters
}

// log.csv's numbers are formatted without printf (std::to_chars) but must be printf's %.17g byte for
// byte: every value class (random bit patterns: normals, subnormals, huge, tiny), signed zeros, NaN, inf.
TEST(ClosedLoop, LogNumbersArePrintfG17) {
  std::mt19937_64 gen(12345);
  const double specials[] = {0.0,
                             -0.0,
                             1.0,
                             -1.0,
                             0.1,
                             1e-320,
                             -4.9e-324,
                             1.7976931348623157e308,
                             1e16,
                             123456789012345678.0,
                             std::numeric_limits<double>::quiet_NaN(),
                             -std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity()};
  for (int i = 0; i < 20000; ++i) {
    LogRow r;
    double v[26];
    for (int j = 0; j < 26; ++j) {
      if (i < 14) {
        v[j] = specials[(i + j) % 14];
      } else if (j % 2 == 0) {
        const std::uint64_t bits = gen();
        std::memcpy(&v[j], &bits, sizeof bits);  // any bit pattern
      } else {
        v[j] =
            std::ldexp(static_cast<double>(gen() >> 11) / 9007199254740992.0 - 0.5, static_cast<int>(gen() % 80) - 40);
      }
    }
    r.t_s = v[0];
    r.q = Vec3(v[1], v[2], v[3]);
    r.v = Vec2(v[4], v[5]);
    r.y_meas_m = Vec2(v[6], v[7]);
    r.phi_meas_rad = v[8];
    r.yd_m = Vec2(v[9], v[10]);
    r.e_m = Vec2(v[11], v[12]);
    r.u_a_V = Vec2(v[13], v[14]);
    r.u_as_V = Vec2(v[15], v[16]);
    r.theta_hat = Vec4(v[17], v[18], v[19], v[20]);
    r.rho_hat = v[21];
    r.yhat_m = Vec2(v[22], v[23]);
    r.yhat_dot_mps = Vec2(v[24], v[25]);
    r.status = static_cast<std::uint8_t>(i % 256);
    std::string expect;
    char buf[40];
    for (const double x : v) {
      std::snprintf(buf, sizeof buf, "%.17g,", x);
      expect += buf;
    }
    expect += std::to_string(i % 256) + "\n";
    std::string got;
    append_log_csv_row(got, r);
    ASSERT_EQ(got, expect) << i;
  }
}

TEST(ClosedLoop, RowsAndTimes) {  // one row per 20 ms from t = 0, T_f = rows * dt
  const ClosedLoopResult r = run("fig3", 1, 3.0);
  ASSERT_EQ(r.rows.size(), 150u);
  EXPECT_EQ(r.rows.front().t_s, 0.0);
  EXPECT_NEAR(r.rows.back().t_s, 2.98, 1e-12);
  EXPECT_NEAR(r.metrics.t_final, 3.0, 1e-12);
  EXPECT_EQ(r.failed_steps, 0u);
  // Row 0: robot at rest at the initial pose, observer at y(0), theta_hat(0) = [1, 0, 0, 0].
  EXPECT_EQ(r.rows[0].v, Vec2::Zero());
  EXPECT_EQ(r.rows[0].q, find_scenario("fig3")->initial_pose);
  EXPECT_EQ(r.rows[0].yhat_m, r.rows[0].y_meas_m);
  EXPECT_EQ(r.rows[0].theta_hat, Vec4(1.0, 0.0, 0.0, 0.0));
  // u_as is u_a clamped to 24 V.
  for (const LogRow& row : r.rows) {
    for (int j = 0; j < 2; ++j) EXPECT_EQ(row.u_as_V(j), std::clamp(row.u_a_V(j), -24.0, 24.0));
  }
}

TEST(ClosedLoop, CsvHeaderAndShape) {  // header names the columns; every line has the same field count
  const std::string csv = format_log_csv(run("fig3", 1, 0.1).rows);
  EXPECT_EQ(csv.rfind("t_s,x0_m,y0_m,phi_rad,", 0), 0u);
  std::size_t lines = 0;
  std::size_t pos = 0;
  while ((pos = csv.find('\n', pos)) != std::string::npos) {
    ++lines;
    ++pos;
  }
  EXPECT_EQ(lines, 6u);
}

TEST(ClosedLoop, WireQuantisationSteps) {  // P_0 in 0.1 mm, phi in 1e-6 rad, commands in 1 mV within +-24 V
  const control::RobotGeometry g;
  control::Measurement m;
  m.y_m = Vec2{12.3456789, -4.56789012};
  m.phi_rad = 0.123456789;
  const control::Measurement q = wire::quantise_measurement(g, m);
  EXPECT_NEAR(q.phi_rad, 0.123457, 1e-12);
  const double x0 = q.y_m(0) - g.lookahead_m * std::cos(q.phi_rad);
  const double y0 = q.y_m(1) - g.lookahead_m * std::sin(q.phi_rad);
  EXPECT_NEAR(x0 / 1e-4, std::round(x0 / 1e-4), 1e-6);
  EXPECT_NEAR(y0 / 1e-4, std::round(y0 / 1e-4), 1e-6);
  EXPECT_LT((q.y_m - m.y_m).norm(), 1e-4);  // rounding of x0, y0 and phi moves y by < 0.1 mm
  EXPECT_NE(q.y_m, m.y_m);
  EXPECT_DOUBLE_EQ(wire::quantise_command(Vec2{12.34567, -3.0004})(0), 12.346);
  EXPECT_DOUBLE_EQ(wire::quantise_command(Vec2{12.34567, -3.0004})(1), -3.0);
  EXPECT_EQ(wire::quantise_command(Vec2{1000.0, -1000.0}), Vec2(24.0, -24.0));
}

TEST(ClosedLoop, WireQuantisationIsApplied) {  // the controller sees the wire's values, the plant the wire's volts
  const ClosedLoopResult r = run("s1", 3, 5.0, true);
  const control::RobotGeometry g;
  for (const LogRow& row : r.rows) {
    const double x0 = row.y_meas_m(0) - g.lookahead_m * std::cos(row.phi_meas_rad);
    ASSERT_NEAR(x0 / 1e-4, std::round(x0 / 1e-4), 1e-5);
    ASSERT_NEAR(row.phi_meas_rad / 1e-6, std::round(row.phi_meas_rad / 1e-6), 1e-5);
    for (int j = 0; j < 2; ++j) ASSERT_NEAR(row.u_as_V(j) * 1e3, std::round(row.u_as_V(j) * 1e3), 1e-6);
  }
}

TEST(ClosedLoop, WireQuantisationBarelyChangesTheRun) {  // 0.1 mm steps are far below the 1 mm noise
  const Metrics a = run("s1", 3, 140.0, false).metrics;
  const Metrics b = run("s1", 3, 140.0, true).metrics;
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(b.rms_e_table3(j), a.rms_e_table3(j), 0.01 * a.rms_e_table3(j));
    EXPECT_NEAR(b.rms_u_table3(j), a.rms_u_table3(j), 0.01 * a.rms_u_table3(j));
    EXPECT_LT(b.e_final(j), 0.1);
  }
}

TEST(ClosedLoop, MetricsConventions) {  // Eq. 57 literal vs Table III's sqrt(sum x_k^2 / T_f) = sqrt(1/dt) literal
  std::vector<LogRow> rows(500);        // 10 s at 20 ms
  for (std::size_t k = 0; k < rows.size(); ++k) {
    rows[k].t_s = 0.02 * static_cast<double>(k);
    rows[k].e_m = Vec2{2.0, k < 250 ? -4.0 : 0.5};
    rows[k].u_a_V = Vec2{k == 10 ? 30.0 : 3.0, -1.0};
    rows[k].u_as_V = Vec2{k == 10 ? 24.0 : 3.0, -1.0};
  }
  const Metrics m = compute_metrics(rows, 0.02, 24.0);
  EXPECT_NEAR(m.rms_e(0), 2.0, 1e-12);
  EXPECT_NEAR(m.rms_e(1), std::sqrt(0.5 * 16.0 + 0.5 * 0.25), 1e-12);
  EXPECT_NEAR(m.rms_e_table3(0), 2.0 * std::sqrt(50.0), 1e-9);
  EXPECT_NEAR(m.rms_u_sat_table3(1), std::sqrt(50.0), 1e-9);
  EXPECT_NEAR(m.rms_u(0), std::sqrt((499.0 * 9.0 + 900.0) / 500.0), 1e-12);
  EXPECT_NEAR(m.rms_u_sat(0), std::sqrt((499.0 * 9.0 + 576.0) / 500.0), 1e-12);
  EXPECT_EQ(m.e_max, Vec2(2.0, 4.0));
  EXPECT_EQ(m.e_final, Vec2(2.0, 0.5));  // the last 5 s only
  EXPECT_EQ(m.u_peak, Vec2(30.0, 1.0));
  EXPECT_NEAR(m.saturated_fraction, 1.0 / 500.0, 1e-15);
  EXPECT_NEAR(m.t_final, 10.0, 1e-12);
}

TEST(ClosedLoop, MetricsJsonHasExactlyTheIssueKeys) {  // metrics.json keys: Table III + the bad-gain flags
  const char* const table3[] = {
      "rms_e", "rms_u",   "rms_u_sat", "rms_e_table3",       "rms_u_table3", "rms_u_sat_table3",
      "e_max", "e_final", "u_peak",    "saturated_fraction", "t_final"};
  const char* const bad_gains[] = {"diverged",           "error_at_settle_m",  "error_max_after_settle_m",
                                   "divergence_bound_m", "chatter_at_limit",   "chatter_sign_changes_per_s",
                                   "estimate_runaway",   "estimate_at_settle", "estimate_final"};
  auto colons = [](const std::string& j) {
    std::size_t n = 0;
    for (char ch : j) n += ch == ':' ? 1 : 0;
    return n;
  };
  const std::string j = format_metrics_json(Metrics{});
  for (const char* k : table3) EXPECT_NE(j.find(std::string("\"") + k + "\":"), std::string::npos) << k;
  for (const char* k : bad_gains) EXPECT_NE(j.find(std::string("\"") + k + "\":"), std::string::npos) << k;
  EXPECT_EQ(colons(j), 20u);
  EXPECT_EQ(j.find("odometry_drift"), std::string::npos);  // only on odometry
  Metrics odo;
  odo.has_odometry = true;
  const std::string jo = format_metrics_json(odo);
  EXPECT_NE(jo.find("\"odometry_drift_max_m\":"), std::string::npos);
  EXPECT_NE(jo.find("\"odometry_drift_final_m\":"), std::string::npos);
  EXPECT_EQ(colons(jo), 22u);
}

TEST(ClosedLoop, EmptyRunMetricsAreZero) {  // no rows: sums and maxima over nothing are 0, T_f = 0
  const Metrics m = compute_metrics({}, 0.02, 24.0);
  for (const Vec2* v : {&m.rms_e, &m.rms_u, &m.rms_u_sat, &m.rms_e_table3, &m.rms_u_table3, &m.rms_u_sat_table3,
                        &m.e_max, &m.e_final, &m.u_peak}) {
    EXPECT_EQ(*v, Vec2::Zero());
  }
  EXPECT_EQ(m.saturated_fraction, 0.0);
  EXPECT_EQ(m.t_final, 0.0);
  unsigned non_finite = 99;
  const std::string j = format_metrics_json(m, &non_finite);
  EXPECT_EQ(non_finite, 0U);
  EXPECT_NE(j.find("\"u_peak\": [0, 0]"), std::string::npos) << j;
}

TEST(ClosedLoop, MaximaStartFromZeroNotFromGarbage) {  // e_M, e_f, u_peak of a short run are its own samples
  std::vector<LogRow> rows(5);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    rows[k].t_s = 0.02 * static_cast<double>(k);
    rows[k].e_m = Vec2{0.001 * static_cast<double>(k), -0.002};
    rows[k].u_a_V = Vec2{3.0, -0.5 * static_cast<double>(k)};
  }
  const Metrics m = compute_metrics(rows, 0.02, 24.0);
  EXPECT_EQ(m.e_max, Vec2(0.004, 0.002));
  EXPECT_EQ(m.e_final, Vec2(0.004, 0.002));  // the whole run is inside the last 5 s
  EXPECT_EQ(m.u_peak, Vec2(3.0, 2.0));
}

TEST(ClosedLoop, NonFiniteSampleMakesItsMetricsNullInJson) {  // never skipped, never "nan" in the JSON
  std::vector<LogRow> rows(3);
  for (std::size_t k = 0; k < rows.size(); ++k) rows[k].t_s = 0.02 * static_cast<double>(k);
  rows[1].u_a_V = Vec2{1.0, std::nan("")};
  const Metrics m = compute_metrics(rows, 0.02, 24.0);
  EXPECT_EQ(m.u_peak(0), 1.0);
  EXPECT_TRUE(std::isnan(m.u_peak(1)));  // not silently the max of the other samples
  EXPECT_TRUE(std::isnan(m.rms_u(1)));
  unsigned non_finite = 0;
  const std::string j = format_metrics_json(m, &non_finite);
  EXPECT_NE(j.find("\"u_peak\": [1, null]"), std::string::npos) << j;
  EXPECT_EQ(j.find("nan"), std::string::npos) << j;
  EXPECT_EQ(non_finite, 3U);  // rms_u[1], rms_u_table3[1], u_peak[1]; nothing else
}

TEST(ClosedLoop, ControllerErrorSendsZeroVolts) {  // a NaN measurement: the step fails, the drivers get 0 V
  const Scenario s = *find_scenario("fig3");
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{std::nan(""), 1.0, 0.0});
  control::TrackingController c(scenario_controller(s, control::ControllerKind::kSofbc, 1.0));
  ClosedLoopOptions lo;
  lo.tf_s = 0.2;
  const ClosedLoopResult r = run_closed_loop(plant, c, lo);
  EXPECT_EQ(r.failed_steps, 10u);
  for (const LogRow& row : r.rows) {
    EXPECT_EQ(row.status, static_cast<std::uint8_t>(control::StepStatus::kNonFiniteInput));
    EXPECT_EQ(row.u_a_V, Vec2::Zero());
    EXPECT_EQ(row.u_as_V, Vec2::Zero());
  }
}

}  // namespace
}  // namespace wmr::sim
