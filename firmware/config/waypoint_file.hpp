// Waypoint files: a CSV route read into the program's one WaypointSpline, and the
// feasibility check of that route against the robot's limits. Robot code: no heap, no stdio FILE reads
// (open/read through a small chunk on the loader's stack, streamed line by line into the spline: no
// copy of the file in RAM), every number parsed strictly (hal/util/strict_number.hpp).
//
// Format (UTF-8/ASCII text, one record per line; '#' starts a comment anywhere on a line; blank lines and
// '\r' are ignored; spaces/tabs around a field are allowed):
//   timed:    header `t_s,x_m,y_m`, then `t, x, y` per line, t strictly increasing (seconds of trajectory
//             time; the robot holds the first point before the first t and the last point after the last)
//   untimed:  header `x_m,y_m`, then `x, y` per line; the times come from the cruise speed and the
//             acceleration limit (timing = cruise, see retime_cruise() below)
// The header must be the first record and must match the configured timing (timed | cruise).
// Ranges: t_s in [0, 1e7], x_m and y_m in [-1e6, 1e6]; at most WaypointSpline::kCapacity (1024) points,
// at least 2; at most kMaxLineBytes characters per line.
//
// Cruise timing (untimed files): a trapezoidal speed profile along the polyline's arc length s: from rest
// with max_accel_mps2 up to cruise_speed_mps, cruise, and down to rest at the last point with the same
// deceleration (a triangle when the route is too short to reach the cruise speed); waypoint i gets the
// time at which the profile reaches its arc length s_i. Corners are NOT slowed down for (the spline
// rounds them at the cruise speed): the feasibility check says where a corner needs more wheel speed
// than the robot has; add points around a sharp corner or lower the cruise speed. Repeated consecutive
// points (a zero-length segment) are an error.
//
// Errors: one line `FILE:LINE: message` (LINE is the line of the offending record; for a file that is
// empty or has fewer than 2 points, the last line; for an unreadable file no line: `FILE: message`).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "firmware/config/robot_config.hpp"  // WaypointTiming
#include "firmware/control/waypoint_spline.hpp"

namespace wmr::config {

struct CruiseTiming {
  double cruise_speed_mps = 0.3;  // > 0
  double max_accel_mps2 = 0.2;    // > 0, tangential (along the path)
  double start_time_s = 0.0;      // trajectory time of the first waypoint
};

enum class WaypointFileStatus : std::uint8_t {
  kOk = 0,
  kUnreadable,     // cannot open / read
  kEmpty,          // no record at all (not even a header)
  kBadHeader,      // the first record is not the header of the configured timing
  kBadField,       // wrong number of fields, or a token that is not a number
  kNonFinite,      // nan / inf / overflow
  kOutOfRange,     // a number outside its documented range
  kNotIncreasing,  // t_s not strictly increasing
  kRepeatedPoint,  // untimed: the same point twice in a row (zero-length segment)
  kTooMany,        // more than WaypointSpline::kCapacity points
  kTooFew,         // fewer than 2 points
  kLineTooLong,    // a line longer than kMaxLineBytes
  kBadTiming,      // cruise timing with a non-positive speed or acceleration
};

inline constexpr std::size_t kMaxLineBytes = 255;
inline constexpr std::size_t kReadChunkBytes =
    512;  // read(2) chunk, on load_waypoint_file()'s stack (plus one line buffer)

struct WaypointFileResult {
  WaypointFileStatus status = WaypointFileStatus::kOk;
  int line = 0;            // 1-based line of the error; 0: the file as a whole
  char message[160] = {};  // without the `FILE:LINE: ` prefix
  std::size_t points = 0;  // waypoints loaded (on success)
  [[nodiscard]] bool ok() const { return status == WaypointFileStatus::kOk; }
};

// Read path into out (cleared first) and build the spline. On error out is left cleared (size 0).
// Call at start-up (out is the program's spline, read-only once the loop runs).
[[nodiscard]] WaypointFileResult load_waypoint_file(const char* path, WaypointTiming timing, const CruiseTiming& cruise,
                                                    control::WaypointSpline& out);

// The same parser on text already in memory (tests, fuzzing); text need not be NUL-terminated.
[[nodiscard]] WaypointFileResult parse_waypoint_text(const char* text, std::size_t size, WaypointTiming timing,
                                                     const CruiseTiming& cruise, control::WaypointSpline& out);

// `FILE:LINE: message` (or `FILE: message` for line 0), one line.
void print_waypoint_error(std::FILE* f, const char* path, const WaypointFileResult& r);

// Trapezoidal timing (see the file comment): the time, after the first waypoint, at which the profile
// reaches arc length s_m of a route of total length total_m (0 <= s_m <= total_m; speed and acceleration
// positive). total time: total_m / v + v / a when total_m >= v^2 / a, else 2 sqrt(total_m / a).
[[nodiscard]] double cruise_time_s(double s_m, double total_m, const CruiseTiming& cruise);

// The program's one waypoint spline (static storage, 32 KB, lives as long as the program): what the
// configuration loader fills for [trajectory] kind = waypoints, and what Trajectory::waypoints() refers to.
[[nodiscard]] control::WaypointSpline& program_waypoint_spline();

// ---- Feasibility of a route against the robot ----
// The limits of the robot in steady state (see configs/examples/small_indoor.ini for how they follow from
// the command limit and the motor model). A limit <= 0 is not checked.
struct RobotLimits {
  double max_wheel_speed_mps = 0.0;  // wheel rim speed reachable at the command limit (= top straight speed)
  double max_accel_mps2 = 0.0;       // acceleration of the output point
  double half_track_m = 0.0;         // b: wheel speeds v +- b omega
};

// Steady-state top speed of a straight run at u_V on both wheels for the paper's actuator model
// tau_a = ka1 u - ka2 X1 v (Eq. 3) with viscous and Coulomb friction (Eq. 52 without d(t)):
//   (2 / r) (ka1 u - ka2 v / r) = D1 v + D2   =>   v = (2 ka1 u / r - D2) / (2 ka2 / r^2 + D1).
[[nodiscard]] double steady_state_speed_mps(double u_V, double ka1_Nm_per_V, double ka2_Nms_per_rad, double r_m,
                                            double viscous, double coulomb);

struct FeasibilityResult {
  std::size_t violating_segments = 0;  // segments with at least one limit exceeded
  double worst_speed_mps = 0.0;        // over the whole route
  double worst_wheel_speed_mps = 0.0;
  double worst_accel_mps2 = 0.0;
};

// Samples every segment (kFeasibilitySamples points) and, when f is not null, prints one warning line per
// violating segment (at most kMaxFeasibilityWarnings, then a count), e.g.
//   prog: warning: t=12.3-14.1 s, segment 17: needs 0.62 m/s, limit 0.45 m/s (wheel speed v+-b*omega)
// The angular rate is the path's turn rate, omega = (x' y'' - y' x'') / |y'|^2 (heading along the path).
inline constexpr int kFeasibilitySamples = 16;
inline constexpr std::size_t kMaxFeasibilityWarnings = 20;
FeasibilityResult check_feasibility(const control::WaypointSpline& spline, const RobotLimits& limits, std::FILE* f,
                                    const char* prog);

}  // namespace wmr::config

namespace wmr::config {

// Before the run (every program that runs a configuration): for [trajectory] kind = waypoints, one info
// line (points, time span) and the feasibility warnings against [robot] wheel_speed_limit_mps,
// accel_limit_mps2 and half_track_m; nothing for the other kinds. Call after controller_config()
// (which loads the spline). Returns the number of violating segments.
std::size_t report_trajectory_feasibility(const RobotConfig& cfg, std::FILE* f, const char* prog);

}  // namespace wmr::config
