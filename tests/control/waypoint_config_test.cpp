// [trajectory] kind = waypoints through the robot configuration (firmware/config): the shipped example
// robot loads, its route is feasible for it, and a bad waypoint file named by the configuration is one
// error line `WAYPOINT_FILE:LINE: message` from controller_config().
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <unistd.h>

#include "firmware/config/robot_config.hpp"
#include "firmware/config/waypoint_file.hpp"

namespace wmr::config {
namespace {

std::string src(const char* rel) { return std::string(WMR_SOURCE_DIR) + "/" + rel; }

TEST(WaypointConfig, ExampleRobotLoadsItsRouteFeasibly) {
  RobotConfig cfg = RobotConfig::paper(PaperScenario::kS1);
  const std::string path = src("configs/examples/small_indoor.ini");
  const ConfigResult r = load_robot_config(path.c_str(), cfg);
  ASSERT_TRUE(r.ok()) << r.message;
  control::ControllerConfig cc;
  const ConfigResult c = controller_config(cfg, cc);
  ASSERT_TRUE(c.ok()) << c.message;
  EXPECT_EQ(cc.trajectory.kind(), control::Trajectory::Kind::kWaypoints);
  EXPECT_EQ(cc.trajectory.spline(), &program_waypoint_spline());
  EXPECT_EQ(program_waypoint_spline().size(), 60u);
  EXPECT_NEAR(program_waypoint_spline().end_time_s(), 11.306 / 0.25 + 0.25 / 0.2, 0.01);
  EXPECT_EQ(cc.geometry.wheel_radius_m, 0.05);
  std::FILE* f = std::tmpfile();
  EXPECT_EQ(report_trajectory_feasibility(cfg, f, "test"), 0u);
  std::rewind(f);
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, f), nullptr);
  std::fclose(f);
  EXPECT_NE(std::string(line).find("test: waypoints: 60 points"), std::string::npos) << line;
  EXPECT_NE(std::string(line).find("0 infeasible segments"), std::string::npos) << line;
  // The same route for a robot limited to 0.2 m/s: warned about (the cruise is 0.25 m/s).
  cfg.wheel_speed_limit_mps = 0.2;
  EXPECT_GT(report_trajectory_feasibility(cfg, nullptr, "test"), 10u);
}

TEST(WaypointConfig, BadWaypointFileIsOneLineWithItsLine) {
  const std::string dir = ::testing::TempDir() + "/wmr_wpcfg_" + std::to_string(::getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  std::ofstream(dir + "/wmr_wpcfg_route.csv") << "t_s,x_m,y_m\n0,0,0\n5,1,0\n4,2,0\n";
  const std::string ini = dir + "/wmr_wpcfg.ini";
  std::ofstream(ini) << "[trajectory]\nkind = waypoints\nwaypoint_file = wmr_wpcfg_route.csv\ntiming = timed\n";
  RobotConfig cfg = RobotConfig::paper(PaperScenario::kS1);
  ASSERT_TRUE(load_robot_config(ini.c_str(), cfg).ok());
  control::ControllerConfig cc;
  const ConfigResult c = controller_config(cfg, cc);
  EXPECT_FALSE(c.ok());
  const std::string want = dir + "/wmr_wpcfg_route.csv:4: t_s = 4 is not after the previous waypoint's 5";
  EXPECT_EQ(std::string(c.message), want);
  // Unreadable: the path, no line.
  std::ofstream(ini) << "[trajectory]\nkind = waypoints\nwaypoint_file = missing.csv\n";
  RobotConfig cfg2 = RobotConfig::paper(PaperScenario::kS1);
  ASSERT_TRUE(load_robot_config(ini.c_str(), cfg2).ok());
  const ConfigResult m = controller_config(cfg2, cc);
  EXPECT_EQ(m.error, ConfigError::kUnreadable);
  EXPECT_EQ(std::string(m.message), dir + "/missing.csv: cannot open the waypoint file: No such file or directory");
}

}  // namespace
}  // namespace wmr::config
