// Waypoint files (firmware/config/waypoint_file.*): timed and untimed CSV routes, every bad-file class
// with its line number, the static capacity boundary through a file, cruise timing within the speed and
// acceleration limits, and the feasibility warnings against the robot's limits.
#include "firmware/config/waypoint_file.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <unistd.h>

namespace wmr::config {
namespace {

using control::Vec2;
using control::WaypointSpline;

WaypointSpline& spline() {
  static WaypointSpline sp;  // 32 KB: static, as in the programs
  return sp;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/wmr_wp_" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

WaypointFileResult load_text(const std::string& text, WaypointTiming timing = WaypointTiming::kTimed,
                             const CruiseTiming& cruise = {}) {
  static int n = 0;  // ctest runs the tests as parallel processes: a file name per process and call
  const std::string path = write_file(std::to_string(::getpid()) + "_" + std::to_string(n++) + ".csv", text);
  return load_waypoint_file(path.c_str(), timing, cruise, spline());
}

std::string printed(const char* path, const WaypointFileResult& r) {
  std::FILE* f = std::tmpfile();
  print_waypoint_error(f, path, r);
  std::rewind(f);
  char buf[512] = {};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  return std::string(buf, n);
}

TEST(WaypointFile, TimedFileWithCommentsBlankLinesSpacesAndCrLf) {
  const WaypointFileResult r = load_text(
      "# a route\r\n\r\n t_s , x_m , y_m \r\n0,0,0  # start\r\n5, 1.5, 0\r\n\t10 ,1.5,2e0\r\n# end\r\n12,0,2");
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.points, 4u);
  ASSERT_TRUE(spline().built());
  EXPECT_EQ(spline().size(), 4u);
  EXPECT_EQ(spline().time_s(2), 10.0);
  EXPECT_EQ(spline().point_m(2), (Vec2{1.5, 2.0}));
  EXPECT_LT((spline().sample(5.0).position_m - Vec2{1.5, 0.0}).norm(), 1e-12);
}

struct BadCase {
  const char* name;
  const char* text;
  WaypointTiming timing;
  WaypointFileStatus status;
  int line;
  const char* fragment;  // in the message
};

class BadWaypointFile : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadWaypointFile, RefusedWithItsLineNumber) {
  const BadCase& c = GetParam();
  const WaypointFileResult r = load_text(c.text, c.timing, CruiseTiming{});
  EXPECT_EQ(r.status, c.status) << r.message;
  EXPECT_EQ(r.line, c.line) << r.message;
  EXPECT_NE(std::string(r.message).find(c.fragment), std::string::npos) << r.message;
  EXPECT_EQ(spline().size(), 0u);  // nothing half-loaded
  const std::string line = printed("route.csv", r);
  EXPECT_EQ(line.rfind("route.csv:" + std::to_string(c.line) + ": ", 0), 0u) << line;
  EXPECT_EQ(line.find('\n'), line.size() - 1) << "one line: " << line;
}

const WaypointTiming kT = WaypointTiming::kTimed;
const WaypointTiming kC = WaypointTiming::kCruise;
INSTANTIATE_TEST_SUITE_P(
    EveryClass, BadWaypointFile,
    ::testing::Values(
        BadCase{"NonIncreasing", "t_s,x_m,y_m\n0,0,0\n1,1,0\n# c\n1,2,0\n", kT, WaypointFileStatus::kNotIncreasing, 5,
                "not after"},
        BadCase{"Decreasing", "t_s,x_m,y_m\n0,0,0\n3,1,0\n2,2,0\n", kT, WaypointFileStatus::kNotIncreasing, 4,
                "not after"},
        BadCase{"NaN", "t_s,x_m,y_m\n0,0,0\n1,nan,0\n", kT, WaypointFileStatus::kNonFinite, 3, "x_m: 'nan'"},
        BadCase{"Inf", "t_s,x_m,y_m\n0,0,0\n1,0,-inf\n", kT, WaypointFileStatus::kNonFinite, 3, "y_m"},
        BadCase{"Overflow", "x_m,y_m\n0,0\n1e999,0\n", kC, WaypointFileStatus::kNonFinite, 3, "x_m"},
        BadCase{"BadToken", "t_s,x_m,y_m\n0,0,0\n1,1.0m,0\n", kT, WaypointFileStatus::kBadField, 3, "is not a number"},
        BadCase{"EmptyField", "t_s,x_m,y_m\n0,,0\n", kT, WaypointFileStatus::kBadField, 2, "x_m"},
        BadCase{"Hex", "t_s,x_m,y_m\n0x1,0,0\n", kT, WaypointFileStatus::kBadField, 2, "t_s"},
        BadCase{"TooManyFields", "t_s,x_m,y_m\n0,0,0,0\n", kT, WaypointFileStatus::kBadField, 2, "4 fields"},
        BadCase{"TooFewFields", "x_m,y_m\n\n0\n", kC, WaypointFileStatus::kBadField, 3, "1 fields"},
        BadCase{"OutOfRange", "t_s,x_m,y_m\n-1,0,0\n", kT, WaypointFileStatus::kOutOfRange, 2, "t_s"},
        BadCase{"OnePoint", "t_s,x_m,y_m\n0,0,0\n# only\n", kT, WaypointFileStatus::kTooFew, 3, "at least 2"},
        BadCase{"HeaderOnly", "x_m,y_m\n", kC, WaypointFileStatus::kTooFew, 1, "0 waypoints"},
        BadCase{"Empty", "", kT, WaypointFileStatus::kEmpty, 1, "empty"},
        BadCase{"CommentsOnly", "# nothing\n\n# here\n", kT, WaypointFileStatus::kEmpty, 3, "empty"},
        BadCase{"NoHeader", "0,0,0\n1,1,1\n", kT, WaypointFileStatus::kBadHeader, 1, "expected the header"},
        BadCase{"TimedFileButCruise", "t_s,x_m,y_m\n0,0,0\n", kC, WaypointFileStatus::kBadHeader, 1, "timing = cruise"},
        BadCase{"UntimedFileButTimed", "\nx_m,y_m\n0,0\n", kT, WaypointFileStatus::kBadHeader, 2, "timing = timed"},
        BadCase{"RepeatedPoint", "x_m,y_m\n0,0\n1,0\n1,0\n", kC, WaypointFileStatus::kRepeatedPoint, 4, "zero-length"}),
    [](const ::testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(WaypointFile, LineTooLongNamesTheLine) {
  const WaypointFileResult r = load_text("t_s,x_m,y_m\n0,0,0\n" + std::string(400, ' ') + "1,1,1\n");
  EXPECT_EQ(r.status, WaypointFileStatus::kLineTooLong);
  EXPECT_EQ(r.line, 3);
}

TEST(WaypointFile, CapacityBoundaryThroughAFile) {
  // 1024 waypoints load; the 1025th is refused on its own line (header on line 1, point k on line k + 1).
  std::string text = "t_s,x_m,y_m\n";
  for (int i = 0; i < 1024; ++i) text += std::to_string(i) + "," + std::to_string(0.01 * i) + ",0\n";
  const WaypointFileResult ok = load_text(text);
  ASSERT_TRUE(ok.ok()) << ok.message;
  EXPECT_EQ(ok.points, 1024u);
  EXPECT_EQ(spline().size(), WaypointSpline::kCapacity);
  text += "1024,10.24,0\n";
  const WaypointFileResult full = load_text(text);
  EXPECT_EQ(full.status, WaypointFileStatus::kTooMany);
  EXPECT_EQ(full.line, 1026);
  EXPECT_NE(std::string(full.message).find("1024"), std::string::npos) << full.message;
  EXPECT_EQ(spline().size(), 0u);
}

TEST(WaypointFile, UnreadableFileHasNoLineNumber) {
  const WaypointFileResult r =
      load_waypoint_file("/nonexistent/route.csv", WaypointTiming::kTimed, CruiseTiming{}, spline());
  EXPECT_EQ(r.status, WaypointFileStatus::kUnreadable);
  EXPECT_EQ(r.line, 0);
  EXPECT_EQ(printed("/nonexistent/route.csv", r),
            "/nonexistent/route.csv: cannot open the waypoint file: No such file or directory\n");
  const WaypointFileResult dir = load_waypoint_file("/", WaypointTiming::kTimed, CruiseTiming{}, spline());
  EXPECT_EQ(dir.status, WaypointFileStatus::kUnreadable) << dir.message;  // a folder: read() fails (EISDIR)
}

TEST(WaypointFile, CruiseNeedsPositiveSpeedAndAcceleration) {
  const WaypointFileResult r = load_text("x_m,y_m\n0,0\n1,0\n", WaypointTiming::kCruise, CruiseTiming{0.0, 0.2, 0.0});
  EXPECT_EQ(r.status, WaypointFileStatus::kBadTiming);
}

TEST(CruiseTiming, TrapezoidAndTriangleProfiles) {
  const CruiseTiming c{0.5, 0.25, 0.0};  // ramp: 2 s, 0.5 m
  EXPECT_DOUBLE_EQ(cruise_time_s(0.0, 10.0, c), 0.0);
  EXPECT_DOUBLE_EQ(cruise_time_s(0.5, 10.0, c), 2.0);
  EXPECT_DOUBLE_EQ(cruise_time_s(5.0, 10.0, c), 2.0 + 4.5 / 0.5);
  EXPECT_DOUBLE_EQ(cruise_time_s(10.0, 10.0, c), 10.0 / 0.5 + 2.0);
  // 0.6 m < 2 ramps: a triangle with peak sqrt(a S) < v, total 2 sqrt(S / a).
  EXPECT_NEAR(cruise_time_s(0.6, 0.6, c), 2.0 * std::sqrt(0.6 / 0.25), 1e-12);
  EXPECT_NEAR(cruise_time_s(0.3, 0.6, c), std::sqrt(0.6 / 0.25), 1e-12);
}

TEST(CruiseTiming, UntimedRouteRespectsSpeedAndAccelerationLimits) {
  // An L-shaped corridor route sampled every 0.1 m with a sharp 90 degree corner at (4, 0). The waypoint
  // times give no segment an average speed above the cruise speed. The C2 spline through them: on the
  // straight legs (more than 0.3 m from the corner) within 2 % of the cruise speed; its acceleration
  // within 1.5 x the limit (a C2 curve must ramp the acceleration that the trapezoid switches: measured
  // 1.36 x in the first segment) and small while cruising. At the sharp corner the rounded spline is faster
  // than the cruise speed (measured +18 %): corners are not slowed for; the feasibility check reports it.
  const CruiseTiming c{0.4, 0.3, 1.0};
  std::string text = "x_m,y_m\n";
  for (int i = 0; i <= 40; ++i) text += std::to_string(0.1 * i) + ",0\n";
  for (int i = 1; i <= 40; ++i) text += "4," + std::to_string(0.1 * i) + "\n";
  const WaypointFileResult r = load_text(text, WaypointTiming::kCruise, c);
  ASSERT_TRUE(r.ok()) << r.message;
  const WaypointSpline& sp = spline();
  ASSERT_EQ(sp.size(), 81u);
  EXPECT_DOUBLE_EQ(sp.start_time_s(), 1.0);
  EXPECT_NEAR(sp.end_time_s(), 1.0 + 8.0 / 0.4 + 0.4 / 0.3, 1e-9);
  for (std::size_t i = 0; i + 1 < sp.size(); ++i) {
    const double avg = (sp.point_m(i + 1) - sp.point_m(i)).norm() / (sp.time_s(i + 1) - sp.time_s(i));
    EXPECT_LE(avg, c.cruise_speed_mps * (1 + 1e-12)) << "segment " << i;
  }
  const double ramp_s = c.cruise_speed_mps / c.max_accel_mps2;
  double v_straight = 0.0, v_corner = 0.0, a_straight = 0.0, a_cruising = 0.0;
  for (double t = 0.0; t < sp.end_time_s() + 1.0; t += 0.005) {
    const control::ReferenceSample s = sp.sample(t);
    const bool near_corner = (s.position_m - Vec2{4.0, 0.0}).norm() < 0.3;
    const double v = s.velocity_mps.norm(), a = s.acceleration_mps2.norm();
    (near_corner ? v_corner : v_straight) = std::fmax(near_corner ? v_corner : v_straight, v);
    if (near_corner) continue;
    a_straight = std::fmax(a_straight, a);
    if (t > sp.start_time_s() + ramp_s + 0.5 && t < sp.end_time_s() - ramp_s - 0.5)
      a_cruising = std::fmax(a_cruising, a);
  }
  EXPECT_LE(v_straight, c.cruise_speed_mps * 1.02);
  EXPECT_GT(v_straight, c.cruise_speed_mps * 0.98);  // it does cruise
  EXPECT_LE(a_straight, c.max_accel_mps2 * 1.5);
  EXPECT_LT(a_cruising, 0.1);  // measured 0.075: the corner's ringing, decaying ~4x per knot
  EXPECT_LE(v_corner, c.cruise_speed_mps * 1.25);
  std::printf(
      "cruise route: straight max speed %.4f m/s (cruise %.2f), corner %.4f m/s; max accel %.4f m/s^2 "
      "(limit %.2f), while cruising %.4f\n",
      v_straight, c.cruise_speed_mps, v_corner, a_straight, c.max_accel_mps2, a_cruising);
}

std::string feasibility_output(const WaypointSpline& sp, const RobotLimits& lim, FeasibilityResult& res) {
  std::FILE* f = std::tmpfile();
  res = check_feasibility(sp, lim, f, "wmr-firmware");
  std::rewind(f);
  std::string out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  std::fclose(f);
  return out;
}

TEST(Feasibility, WarnsWithTimeAndSegmentForAnInfeasibleRouteOnly) {
  // 0.1 m/s legs with one fast leg (9 m in 10 s, segment 2: t = 20-30 s) the 0.45 m/s robot cannot do.
  ASSERT_TRUE(load_text("t_s,x_m,y_m\n0,0,0\n10,1,0\n20,2,0\n30,11,0\n40,12,0\n50,13,0\n60,14,0\n70,15,0\n").ok());
  FeasibilityResult res;
  const std::string bad = feasibility_output(spline(), RobotLimits{0.45, 0.5, 0.1}, res);
  EXPECT_GE(res.violating_segments, 1u);
  EXPECT_NE(bad.find("wmr-firmware: warning: t=20.0-30.0 s, segment 2: needs "), std::string::npos) << bad;
  EXPECT_NE(bad.find("limit 0.45 m/s (speed)"), std::string::npos) << bad;
  EXPECT_EQ(bad.find("segment 6:"), std::string::npos) << bad;  // the slow legs far from it are fine
  EXPECT_EQ(bad.find("segment 0:"), std::string::npos) << bad;
  EXPECT_GT(res.worst_speed_mps, 0.9);
  // Acceleration too: a 0.05 m/s^2 robot.
  feasibility_output(spline(), RobotLimits{2.0, 0.05, 0.1}, res);
  EXPECT_GE(res.violating_segments, 1u);

  // The same route with a robot that can do 2 m/s and 1 m/s^2: no warning at all.
  const std::string good = feasibility_output(spline(), RobotLimits{2.0, 1.0, 0.1}, res);
  EXPECT_EQ(res.violating_segments, 0u);
  EXPECT_EQ(good, "");
}

TEST(Feasibility, TightTurnNeedsWheelSpeed) {
  // Speed below the limit, but a tight turn: the outer wheel needs v + b omega above it.
  ASSERT_TRUE(load_text("t_s,x_m,y_m\n0,0,0\n4,1,0\n5,1.2,0.2\n6,1.2,0.4\n10,1.2,1.4\n").ok());
  FeasibilityResult res;
  const RobotLimits lim{0.40, 0.0, 0.3};
  const std::string out = feasibility_output(spline(), lim, res);
  EXPECT_LT(res.worst_speed_mps, 0.40);
  EXPECT_GT(res.worst_wheel_speed_mps, 0.40);
  EXPECT_NE(out.find("(wheel speed v+b*omega in the turn)"), std::string::npos) << out;
  // Without the track width the same route is feasible.
  feasibility_output(spline(), RobotLimits{0.40, 0.0, 0.0}, res);
  EXPECT_EQ(res.violating_segments, 0u);
}

TEST(Feasibility, SteadyStateSpeedOfThePaperRobot) {
  // Table I/II at 24 V with Eq. 52's friction: (2 1.92 24 / 0.1 - 0.5) / (2 1.84 / 0.01 + 0.8) = 2.4976 m/s.
  EXPECT_NEAR(steady_state_speed_mps(24.0, 1.92, 1.84, 0.1, 0.8, 0.5), 921.1 / 368.8, 1e-12);
  EXPECT_EQ(steady_state_speed_mps(0.0, 1.92, 1.84, 0.1, 0.8, 0.5), 0.0);  // Coulomb friction holds it
}

TEST(WaypointFile, ProgramSplineIsOneStaticObject) {
  EXPECT_EQ(&program_waypoint_spline(), &program_waypoint_spline());
}

}  // namespace
}  // namespace wmr::config
