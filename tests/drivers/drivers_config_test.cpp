// [drivers] of the robot configuration (firmware/config, issue 11) for the vesc profile: the keys parse
// into RobotConfig, equal VESC ids are refused with the line, a bad value names the key. Label drivers.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <string>

#include "firmware/config/robot_config.hpp"

namespace {
using namespace wmr::config;

ConfigResult load(const std::string& text, RobotConfig& c) {
  c = RobotConfig::paper(PaperScenario::kS1);
  return load_robot_config_text(text.data(), text.size(), "t.ini", c);
}

TEST(DriversConfig, VescKeysParse) {
  RobotConfig c;
  const ConfigResult r = load(
      "[drivers]\nprofile = vesc\nvesc_right_id = 7\nvesc_left_id = 9\nvesc_nominal_V = 25.2\n"
      "vesc_max_duty = 0.9\nvesc_status_timeout_cycles = 5\nvesc_min_input_V = 18\n",
      c);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(c.driver_profile, DriverProfileKind::kVesc);
  EXPECT_EQ(c.vesc_right_id, 7);
  EXPECT_EQ(c.vesc_left_id, 9);
  EXPECT_DOUBLE_EQ(c.vesc_nominal_V, 25.2);
  EXPECT_DOUBLE_EQ(c.vesc_max_duty, 0.9);
  EXPECT_EQ(c.vesc_status_timeout_cycles, 5U);
  EXPECT_DOUBLE_EQ(c.vesc_min_input_V, 18.0);
}

TEST(DriversConfig, EqualVescIdsRefused) {
  RobotConfig c;
  const ConfigResult r = load("[drivers]\nprofile = vesc\nvesc_right_id = 4\nvesc_left_id = 4\n", c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::strstr(r.message, "vesc_left_id"), nullptr) << r.message;
}

TEST(DriversConfig, OutOfRangeNamesTheKey) {
  RobotConfig c;
  const ConfigResult r = load("[drivers]\nprofile = vesc\nvesc_max_duty = 1.5\n", c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::strstr(r.message, "vesc_max_duty"), nullptr) << r.message;
  const ConfigResult r2 = load("[drivers]\nprofile = can\n", c);
  EXPECT_FALSE(r2.ok());
}

// cia402: node ids the file does not set are 5 / 6 (nodes 1-4 collide with the project's frames in the
// predefined connection set); nodes 1 or 2 set in the file are refused with the line and the reason.
TEST(DriversConfig, Cia402NodeDefaultsAndIdPlan) {
  RobotConfig c;
  ASSERT_TRUE(load("[drivers]\nprofile = cia402\n", c).ok());
  EXPECT_EQ(c.right_node_id, 5);
  EXPECT_EQ(c.left_node_id, 6);
  ASSERT_TRUE(load("[bus]\nright_node_id = 10\n[drivers]\nprofile = cia402\n", c).ok());
  EXPECT_EQ(c.right_node_id, 10);
  EXPECT_EQ(c.left_node_id, 6);
  const ConfigResult r = load("[bus]\nright_node_id = 1\nleft_node_id = 2\n[drivers]\nprofile = cia402\n", c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::strstr(r.message, "t.ini:2:"), nullptr) << r.message;
  EXPECT_NE(std::strstr(r.message, "PoseHeading 0x301"), nullptr) << r.message;
  ASSERT_TRUE(load("[drivers]\nprofile = native\n", c).ok());  // native keeps its DBC ids 1 / 2
  EXPECT_EQ(c.right_node_id, 1);
}

// Implausible robot values warn with the key and the plausible range (a centimetre slip: 8.25 m); the key
// [robot] plausibility_warnings = 0 silences them; the paper robot warns of nothing.
TEST(DriversConfig, PlausibilityWarnings) {
  RobotConfig c;
  std::array<PlausibilityWarning, kMaxPlausibilityWarnings> w{};
  ASSERT_TRUE(load("", c).ok());
  EXPECT_EQ(plausibility_warnings(c, w.data(), w.size()), 0U);
  ASSERT_TRUE(load("[robot]\nwheel_radius_m = 8.25\n[drivers]\ncia402_gear_ratio = 480\n", c).ok());
  ASSERT_EQ(plausibility_warnings(c, w.data(), w.size()), 2U);
  EXPECT_STREQ(w[0].section, "robot");
  EXPECT_STREQ(w[0].key, "wheel_radius_m");
  EXPECT_DOUBLE_EQ(w[0].value, 8.25);
  EXPECT_DOUBLE_EQ(w[0].plausible_max, 0.5);
  EXPECT_STREQ(w[1].section, "drivers");
  EXPECT_STREQ(w[1].key, "cia402_gear_ratio");
  ASSERT_TRUE(load("[robot]\nwheel_radius_m = 8.25\nplausibility_warnings = 0\n", c).ok());
  EXPECT_EQ(plausibility_warnings(c, w.data(), w.size()), 0U);
}

}  // namespace
