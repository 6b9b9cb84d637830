// Config parser: paper defaults, key = value lines with comments, errors with line numbers, mismatch.
#include "sim/config.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace wmr::sim {
namespace {

TEST(Config, DefaultsAreThePapers) {  // Tables I-II, Eq. 52, 24 V, sigma 1 mm, RK4 at 1 ms
  const SimConfig c;
  EXPECT_EQ(c.params.wheel_radius_m, 0.1);
  EXPECT_EQ(c.params.half_track_m, 0.3);
  EXPECT_EQ(c.params.com_offset_m, 0.05);
  EXPECT_EQ(c.params.lookahead_m, 0.15);
  EXPECT_EQ(c.params.platform_mass_kg, 10.0);
  EXPECT_EQ(c.params.wheel_mass_kg, 0.2);
  EXPECT_EQ(c.params.platform_inertia_kgm2, 3.0);
  EXPECT_EQ(c.params.wheel_inertia_kgm2, 0.006);
  EXPECT_EQ(c.params.ka1_Nm_per_V, 1.92);
  EXPECT_EQ(c.params.ka2_Nms_per_rad, 1.84);
  EXPECT_EQ(c.params.u_max_V, 24.0);
  EXPECT_EQ(c.params.viscous_friction, 0.8);
  EXPECT_EQ(c.params.coulomb_friction, 0.5);
  EXPECT_EQ(c.params.disturbance_amp, 10.0);
  EXPECT_EQ(c.params.disturbance_omega_radps, 0.05);
  EXPECT_EQ(c.params.noise_sigma_m, 1e-3);
  EXPECT_EQ(c.options.integrator, Integrator::kRk4);
  EXPECT_EQ(c.options.step_s, 1e-3);
  EXPECT_EQ(c.mismatch_pct, 0.0);
}

TEST(Config, ParsesKeysCommentsAndBlanks) {  // every kind of value, whitespace and comments tolerated
  SimConfig c;
  const std::string err = apply_config_text(
      "# robot\n"
      "  mc_kg = 12.5   # heavier\n"
      "\n"
      "ka1=2.0\n"
      "integrator = euler\n"
      "step_s = 0.02\n"
      "friction = off\n"
      "disturbance = true\n"
      "seed = 1234\n"
      "mismatch_pct = -10\n",
      c);
  ASSERT_EQ(err, "");
  EXPECT_EQ(c.params.platform_mass_kg, 12.5);
  EXPECT_EQ(c.params.ka1_Nm_per_V, 2.0);
  EXPECT_EQ(c.options.integrator, Integrator::kEuler);
  EXPECT_EQ(c.options.step_s, 0.02);
  EXPECT_TRUE(c.step_set);
  EXPECT_FALSE(c.options.model.friction);
  EXPECT_TRUE(c.options.model.disturbance);
  EXPECT_EQ(c.options.seed, 1234u);
  EXPECT_EQ(c.mismatch_pct, -10.0);
  EXPECT_NEAR(c.plant_params().platform_mass_kg, 11.25, 1e-12);  // mismatch applied on top
}

TEST(Config, ErrorsNameTheLine) {  // unknown keys, bad numbers, missing '=' and bad ranges are rejected
  SimConfig c;
  EXPECT_EQ(apply_config_text("mc_kg = 1\nfoo = 2\n", c), "line 2: unknown key 'foo'");
  EXPECT_NE(apply_config_text("mc_kg = heavy\n", c).find("line 1: bad number"), std::string::npos);
  EXPECT_NE(apply_config_text("\n\nmc_kg 3\n", c).find("line 3"), std::string::npos);
  EXPECT_NE(apply_config_text("r_m = 0\n", c), "");
  EXPECT_NE(apply_config_text("viscous_friction = -1\n", c), "");
  EXPECT_NE(apply_config_text("mismatch_pct = -100\n", c), "");
  EXPECT_NE(apply_config_text("integrator = midpoint\n", c), "");
  EXPECT_NE(apply_config_text("friction = maybe\n", c), "");
  EXPECT_NE(apply_config_text("seed = -3\n", c), "");
  EXPECT_NE(apply_config_text("step_s = nan\n", c), "");
}

TEST(Config, ShippedPaperFileEqualsDefaults) {  // sim/paper_defaults.cfg lists every key with its default
  SimConfig from_file;
  ASSERT_EQ(apply_config_file(WMR_SIM_PAPER_CFG, from_file), "");
  const SimConfig d;
  const PlantParams& a = from_file.params;
  const PlantParams& b = d.params;
  EXPECT_EQ(a.wheel_radius_m, b.wheel_radius_m);
  EXPECT_EQ(a.half_track_m, b.half_track_m);
  EXPECT_EQ(a.com_offset_m, b.com_offset_m);
  EXPECT_EQ(a.lookahead_m, b.lookahead_m);
  EXPECT_EQ(a.platform_mass_kg, b.platform_mass_kg);
  EXPECT_EQ(a.wheel_mass_kg, b.wheel_mass_kg);
  EXPECT_EQ(a.platform_inertia_kgm2, b.platform_inertia_kgm2);
  EXPECT_EQ(a.wheel_inertia_kgm2, b.wheel_inertia_kgm2);
  EXPECT_EQ(a.ka1_Nm_per_V, b.ka1_Nm_per_V);
  EXPECT_EQ(a.ka2_Nms_per_rad, b.ka2_Nms_per_rad);
  EXPECT_EQ(a.u_max_V, b.u_max_V);
  EXPECT_EQ(a.viscous_friction, b.viscous_friction);
  EXPECT_EQ(a.coulomb_friction, b.coulomb_friction);
  EXPECT_EQ(a.disturbance_amp, b.disturbance_amp);
  EXPECT_EQ(a.disturbance_omega_radps, b.disturbance_omega_radps);
  EXPECT_EQ(a.noise_sigma_m, b.noise_sigma_m);
  EXPECT_EQ(a.heading_noise_sigma_rad, b.heading_noise_sigma_rad);
  EXPECT_EQ(from_file.options.integrator, d.options.integrator);
  EXPECT_EQ(from_file.options.step_s, d.options.step_s);
  EXPECT_EQ(from_file.options.seed, d.options.seed);
  EXPECT_EQ(from_file.options.model.friction, d.options.model.friction);
  EXPECT_EQ(from_file.options.model.disturbance, d.options.model.disturbance);
  EXPECT_EQ(from_file.mismatch_pct, d.mismatch_pct);
}

TEST(Config, ReadsFile) {  // the file variant, and a missing file is an error
  const std::string path = ::testing::TempDir() + "wmr_sim_config_test.cfg";
  {
    std::ofstream f(path);
    f << "noise_sigma_m = 0.002\nu_max_V = 12\n";
  }
  SimConfig c;
  ASSERT_EQ(apply_config_file(path, c), "");
  EXPECT_EQ(c.params.noise_sigma_m, 0.002);
  EXPECT_EQ(c.params.u_max_V, 12.0);
  std::remove(path.c_str());
  EXPECT_NE(apply_config_file(path, c), "");
}

}  // namespace
}  // namespace wmr::sim
