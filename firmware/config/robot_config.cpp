// The robot configuration: key table, INI parsing with inih from a static buffer, fingerprint, printing.
// See robot_config.hpp. Robot code: no heap (inih runs with its stack line buffer), no exceptions.
#include "firmware/config/robot_config.hpp"

#include "firmware/config/waypoint_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <type_traits>
#include <utility>

#include "hal/util/regular_file.hpp"
#include "hal/util/strict_number.hpp"

extern "C" {
#include <ini.h>  // Debian libinih-dev (r55): runtime settings as globals (ini_stop_on_first_error ...)
}

// Messages go into fixed buffers (ConfigResult::message) and are cut at their size on purpose.
#if defined(__GNUC__) && !defined(__clang__)  // clang has no -Wformat-truncation
#pragma GCC diagnostic ignored "-Wformat-truncation"
#endif

namespace wmr::config {

namespace {

// ---------------------------------------------------------------------------------------------------------
// The key table. One line per key: section, name, unit, range (every value), where the value lives, help.
// The order is the canonical order (--print-config, the fingerprint).
// Truly read-only (.rodata, also in a position-independent executable): no pointer in the table, so no
// load-time relocation. The texts are char arrays (KeyInfo), the value is found by its byte offset in
// RobotConfig (offsetof; RobotConfig is standard-layout, static_assert'ed) and its field kind, both derived
// from the field expression at compile time, and read/written with memcpy.
enum class FieldKind : std::uint8_t { kDouble, kInt32, kInt64, kUint32, kEnum8, kChars };
struct KeyDef {
  KeyInfo info;
  FieldKind field;
  std::uint32_t offset;    // of the field in RobotConfig (kReal: `count` contiguous doubles)
  std::uint32_t text_cap;  // kText: the char array's size
};
static_assert(std::is_standard_layout_v<RobotConfig>, "offsetof needs a standard-layout RobotConfig");
static_assert(std::is_standard_layout_v<control::Vec2> && sizeof(control::Vec2) == 2 * sizeof(double) &&
                  std::is_standard_layout_v<control::Vec4> && sizeof(control::Vec4) == 4 * sizeof(double),
              "a fixed-size Eigen vector is its coefficients (kReal vectors are `count` contiguous doubles)");

template <typename T>
[[maybe_unused]] inline constexpr bool kAlwaysFalse = false;  // clang: used only in discarded branches

// The kind of an integer/word field, from its type.
template <typename T>
consteval FieldKind int_kind() {
  if constexpr (std::is_same_v<T, int>) {
    return FieldKind::kInt32;
  } else if constexpr (std::is_same_v<T, long long>) {
    return FieldKind::kInt64;
  } else if constexpr (std::is_same_v<T, std::uint32_t>) {
    return FieldKind::kUint32;
  } else if constexpr (std::is_enum_v<T> && sizeof(T) == 1 && std::is_unsigned_v<std::underlying_type_t<T>>) {
    return FieldKind::kEnum8;
  } else {
    static_assert(kAlwaysFalse<T>, "unsupported field type: add a FieldKind");
    return FieldKind::kChars;
  }
}

// A real key's field: a double (count 1) or a fixed-size Eigen vector of `count` doubles.
template <typename T, unsigned kCount>
consteval std::uint32_t real_offset(std::size_t offset) {
  static_assert((kCount == 1 && std::is_same_v<T, double>) ||
                    (kCount > 1 && std::is_same_v<T, Eigen::Matrix<double, static_cast<int>(kCount), 1>>),
                "a kReal key's field is a double or an Eigen vector of `count` doubles");
  return static_cast<std::uint32_t>(offset);
}

template <typename T, std::size_t kCap>
consteval std::uint32_t text_offset(std::size_t offset) {
  static_assert(std::is_same_v<T, char[kCap]>, "a kText key's field is a char array of the given capacity");
  return static_cast<std::uint32_t>(offset);
}

constexpr double kGainMax = 1e6;
constexpr double kGeomMin_m = 1e-3;  // r, b, L > 0 (L non-zero: det J = L, Eq. 49)
constexpr double kGeomMax_m = 10.0;
constexpr double kPosMax_m = 1e6;  // trajectory coordinates

// The field's type (a member path of RobotConfig, e.g. sofbc.k1).
#define WMR_FIELD_TYPE(field) std::remove_cvref_t<decltype(std::declval<RobotConfig&>().field)>
#define WMR_REAL(sec, name, unit, n, lo, hi, hashed, field, help)                       \
  KeyDef {                                                                              \
    {sec, name, unit, KeyType::kReal, n, lo, hi, "", hashed, help}, FieldKind::kDouble, \
        real_offset<WMR_FIELD_TYPE(field), n>(offsetof(RobotConfig, field)), 0          \
  }
#define WMR_INT(sec, name, unit, lo, hi, hashed, field, help)                                         \
  KeyDef {                                                                                            \
    {sec, name, unit, KeyType::kInt, 1, lo, hi, "", hashed, help}, int_kind<WMR_FIELD_TYPE(field)>(), \
        static_cast<std::uint32_t>(offsetof(RobotConfig, field)), 0                                   \
  }
#define WMR_WORD(sec, name, words, hashed, field, help)                                               \
  KeyDef {                                                                                            \
    {sec, name, "", KeyType::kWord, 1, 0, 0, words, hashed, help}, int_kind<WMR_FIELD_TYPE(field)>(), \
        static_cast<std::uint32_t>(offsetof(RobotConfig, field)), 0                                   \
  }
#define WMR_TEXT(sec, name, cap, hashed, field, help)                              \
  KeyDef {                                                                         \
    {sec, name, "", KeyType::kText, 1, 0, 0, "", hashed, help}, FieldKind::kChars, \
        text_offset<WMR_FIELD_TYPE(field), cap>(offsetof(RobotConfig, field)), cap \
  }

// The key table stays one line per key (read and reviewed row by row).
// clang-format off
constexpr KeyDef kKeys[] = {
    // [robot]: the controller's view of the robot (Table I, Eq. 49)
    WMR_REAL("robot", "wheel_radius_m", "m", 1, kGeomMin_m, kGeomMax_m, true, geometry.wheel_radius_m, "r"),
    WMR_REAL("robot", "half_track_m", "m", 1, kGeomMin_m, kGeomMax_m, true, geometry.half_track_m, "b (half the track width)"),
    WMR_REAL("robot", "axle_offset_m", "m", 1, 0.0, kGeomMax_m, true, axle_offset_m, "d, P_C from P_0 (plant default; the controller does not use it)"),
    WMR_REAL("robot", "lookahead_m", "m", 1, kGeomMin_m, kGeomMax_m, true, geometry.lookahead_m, "L of Eq. 49 (non-zero)"),
    WMR_REAL("robot", "wheel_speed_limit_mps", "m/s", 1, 0.0, 100.0, false, wheel_speed_limit_mps, "steady-state wheel rim speed at the command limit: waypoint feasibility, 0 = unchecked"),
    WMR_REAL("robot", "accel_limit_mps2", "m/s^2", 1, 0.0, 1000.0, false, accel_limit_mps2, "output-point acceleration limit: waypoint feasibility, 0 = unchecked"),
    WMR_INT("robot", "plausibility_warnings", "", 0, 1, false, plausibility_warnings, "1: warn on implausible robot values (configs/README.md), 0: silent"),
    // [controller]: SOFBC Eqs. 12-20, OFBC Eqs. 54-56, adaptive bound Eqs. 16-18
    WMR_WORD("controller", "kind", "sofbc|ofbc", true, kind, "which controller runs"),
    WMR_REAL("controller", "sofbc_K1", "V", 2, 0.0, kGainMax, true, sofbc.k1, "K1 diagonal (Eq. 17)"),
    WMR_REAL("controller", "sofbc_K2", "V", 2, 0.0, kGainMax, true, sofbc.k2, "K2 diagonal (Eq. 17)"),
    WMR_REAL("controller", "sofbc_Lambda_per_s", "1/s", 1, 0.0, kGainMax, true, sofbc.lambda, "Lambda = lambda I (Eq. 12)"),
    WMR_REAL("controller", "sofbc_kd_per_s", "1/s", 1, 0.0, kGainMax, true, sofbc.kd, "observer gain k_d (Eqs. 19-20)"),
    WMR_REAL("controller", "sofbc_eps_t", "", 1, 0.0, kGainMax, true, sofbc.eps_t, "epsilon_t of the robust term (Eq. 17)"),
    WMR_REAL("controller", "sofbc_nu", "", 1, 1e-6, kGainMax, true, sofbc.nu, "nu of Eq. 17 (not in the paper)"),
    WMR_REAL("controller", "sofbc_sat_M", "", 1, 1e-9, kGainMax, true, sofbc.sat.bound, "bound M of s(x) = M tanh(k x / M) (Definition 2)"),
    WMR_REAL("controller", "sofbc_sat_slope", "", 1, 1e-9, kGainMax, true, sofbc.sat.slope, "slope k = s'(0) of s(x)"),
    WMR_REAL("controller", "sofbc_Gamma", "", 4, 0.0, kGainMax, true, sofbc.adaptive.gamma, "Gamma diagonal (Eq. 18)"),
    WMR_REAL("controller", "sofbc_sigma", "", 4, 0.0, kGainMax, true, sofbc.adaptive.sigma, "sigma diagonal (Eq. 18)"),
    WMR_REAL("controller", "sofbc_theta0", "", 4, 0.0, kGainMax, true, sofbc.adaptive.theta0, "a-priori theta0 (Eq. 18)"),
    WMR_REAL("controller", "sofbc_theta_hat0", "", 4, 0.0, kGainMax, true, sofbc.adaptive.theta_hat_init, "theta_hat(0)"),
    WMR_REAL("controller", "command_limit_V", "V", 1, 0.0, 1e4, true, sofbc.command_limit_V, "SOFBC |u_a| limit per wheel, 0 = the paper's law"),
    WMR_REAL("controller", "ofbc_K1", "V", 2, 0.0, kGainMax, true, ofbc.k1, "K1 diagonal (Eq. 54)"),
    WMR_REAL("controller", "ofbc_K2", "V", 2, 0.0, kGainMax, true, ofbc.k2, "K2 diagonal (Eq. 54)"),
    WMR_REAL("controller", "ofbc_Lambda_per_s", "1/s", 1, 0.0, kGainMax, true, ofbc.lambda, "Lambda (Eqs. 54-56)"),
    WMR_REAL("controller", "ofbc_kd_per_s", "1/s", 1, 0.0, kGainMax, true, ofbc.kd, "observer gain k_d (Eqs. 55-56)"),
    WMR_REAL("controller", "ofbc_eps_t", "", 1, 0.0, kGainMax, true, ofbc.eps_t, "epsilon_t (Eq. 54)"),
    WMR_REAL("controller", "ofbc_Gamma", "", 4, 0.0, kGainMax, true, ofbc.adaptive.gamma, "Gamma diagonal (Eq. 18)"),
    WMR_REAL("controller", "ofbc_sigma", "", 4, 0.0, kGainMax, true, ofbc.adaptive.sigma, "sigma diagonal (Eq. 18)"),
    WMR_REAL("controller", "ofbc_theta0", "", 4, 0.0, kGainMax, true, ofbc.adaptive.theta0, "a-priori theta0 (Eq. 18)"),
    WMR_REAL("controller", "ofbc_theta_hat0", "", 4, 0.0, kGainMax, true, ofbc.adaptive.theta_hat_init, "theta_hat(0)"),
    // [loop]
    WMR_INT("loop", "rate_hz", "Hz", kRateMin_hz, kRateMax_hz, true, rate_hz, "control rate; dt = 1/rate everywhere"),
    WMR_WORD("loop", "mode", "realtime|lockstep", false, mode, "firmware/emulator loop"),
    WMR_REAL("loop", "duration_s", "s", 1, 0.0, 1e7, false, duration_s, "run length, 0 = until stopped"),
    WMR_INT("loop", "lockstep_timeout_ms", "ms", 1, 3600000, false, lockstep_timeout_ms, "lockstep wait for the plant"),
    WMR_INT("loop", "max_lockstep_timeouts", "", 0, 1000000, false, max_lockstep_timeouts, "in a row before exit 3 (0 = never)"),
    // [supervisor] (limits in cycles scale with the rate in seconds; speeds are per second)
    WMR_INT("supervisor", "pose_stale_cycles", "cycles", 1, 1000, true, supervisor.pose_stale_cycles, "pose data age limit"),
    WMR_INT("supervisor", "status_stale_cycles", "cycles", 1, 1000, true, supervisor.status_stale_cycles, "MotorStatus data age limit"),
    WMR_INT("supervisor", "heartbeat_stale_cycles", "cycles", 1, 10000, true, supervisor.heartbeat_stale_cycles, "heartbeat age limit (sent every 5 cycles)"),
    WMR_REAL("supervisor", "max_speed_mps", "m/s", 1, 0.1, 100.0, true, supervisor.max_speed_mps, "pose plausibility: speed of P_0"),
    WMR_REAL("supervisor", "max_yaw_rate_radps", "rad/s", 1, 0.1, 1000.0, true, supervisor.max_yaw_rate_radps, "pose plausibility: yaw rate"),
    WMR_REAL("supervisor", "pose_jump_tolerance_m", "m", 1, 0.0, 10.0, true, supervisor.pose_jump_tolerance_m, "plausibility tolerance"),
    WMR_REAL("supervisor", "pose_jump_tolerance_rad", "rad", 1, 0.0, 4.0, true, supervisor.pose_jump_tolerance_rad, "plausibility tolerance"),
    WMR_INT("supervisor", "pose_implausible_run_limit", "poses", 1, 1000, true, supervisor.pose_implausible_run_limit, "rejected in a row: FAULT"),
    WMR_WORD("supervisor", "controller_reset", "full|observer|none", true, controller_reset, "after a control gap: reset all, the observer only (theta_hat kept), or nothing"),
    // [bus]
    WMR_TEXT("bus", "interface", kTextChars, false, bus_interface, "socketcan:IFACE | udp:GROUP[:PORT] | loopback"),
    WMR_INT("bus", "right_node_id", "", 1, 127, true, right_node_id, "right driver node (native: 1)"),
    WMR_INT("bus", "left_node_id", "", 1, 127, true, left_node_id, "left driver node (native: 2)"),
    // [drivers]
    WMR_WORD("drivers", "profile", "native|vesc|cia402", true, driver_profile, "motor-driver protocol (firmware/drivers)"),
    WMR_INT("drivers", "vesc_right_id", "", 0, 254, true, vesc_right_id, "VESC id of the right wheel"),
    WMR_INT("drivers", "vesc_left_id", "", 0, 254, true, vesc_left_id, "VESC id of the left wheel"),
    WMR_REAL("drivers", "vesc_nominal_V", "V", 1, 1.0, 100.0, true, vesc_nominal_V, "V_in until the first STATUS_5"),
    WMR_REAL("drivers", "vesc_max_duty", "", 1, 0.01, 1.0, true, vesc_max_duty, "|duty| clamp"),
    WMR_INT("drivers", "vesc_status_timeout_cycles", "cycles", 1, 1000, true, vesc_status_timeout_cycles, "VESC status age limit: driver lost"),
    WMR_REAL("drivers", "vesc_min_input_V", "V", 1, 0.0, 100.0, true, vesc_min_input_V, "undervoltage fault below (0 = off; 18 V: 6S lithium at 3.0 V/cell)"),
    WMR_REAL("drivers", "vesc_max_input_V", "V", 1, 1.0, 100.0, true, vesc_max_input_V, "V_in above: implausible, not used for the duty"),
    WMR_REAL("drivers", "vesc_vin_step_max_V", "V", 1, 0.1, 100.0, true, vesc_vin_step_max_V, "V_in step per STATUS_5 above: implausible"),
    WMR_REAL("drivers", "vesc_vin_agree_V", "V", 1, 0.1, 100.0, true, vesc_vin_agree_V, "|V_in right - left| above: driver fault"),
    WMR_REAL("drivers", "cia402_torque_per_volt_Nm_per_V", "N m/V", 1, 0.01, 100.0, true, cia402_torque_per_volt_Nm_per_V, "cia402: wheel torque per volt of u_a"),
    WMR_REAL("drivers", "cia402_gear_ratio", "", 1, 1.0, 1000.0, true, cia402_gear_ratio, "cia402: wheel torque / motor torque"),
    WMR_INT("drivers", "cia402_max_torque_permille", "per mille", 1, 32767, true, cia402_max_torque_permille, "cia402: 0x6072 max torque"),
    // [trajectory]
    WMR_WORD("trajectory", "kind", "paper|circle|line|figure_eight|waypoints", true, trajectory.kind, "reference y_d(t)"),
    WMR_REAL("trajectory", "paper_center_x_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.paper.center_x_m, "x_g (Eq. 53)"),
    WMR_REAL("trajectory", "paper_center_y_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.paper.center_y_m, "y_g (Eq. 53)"),
    WMR_REAL("trajectory", "paper_radius_m", "m", 1, 0.0, kPosMax_m, true, trajectory.paper.radius_m, "R (Eq. 53)"),
    WMR_REAL("trajectory", "paper_omega_radps", "rad/s", 1, -100.0, 100.0, true, trajectory.paper.omega_radps, "omega_r (Eq. 53)"),
    WMR_REAL("trajectory", "paper_c1", "", 1, -100.0, 100.0, true, trajectory.paper.c1, "c1 (Eq. 53)"),
    WMR_REAL("trajectory", "paper_c2", "", 1, -100.0, 100.0, true, trajectory.paper.c2, "c2 (Eq. 53)"),
    WMR_REAL("trajectory", "circle_center_x_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.circle.center_x_m, ""),
    WMR_REAL("trajectory", "circle_center_y_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.circle.center_y_m, ""),
    WMR_REAL("trajectory", "circle_radius_m", "m", 1, 0.0, kPosMax_m, true, trajectory.circle.radius_m, ""),
    WMR_REAL("trajectory", "circle_omega_radps", "rad/s", 1, -100.0, 100.0, true, trajectory.circle.omega_radps, "> 0: counter-clockwise"),
    WMR_REAL("trajectory", "circle_phase_rad", "rad", 1, -100.0, 100.0, true, trajectory.circle.phase_rad, ""),
    WMR_REAL("trajectory", "line_start_x_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.line.start_x_m, ""),
    WMR_REAL("trajectory", "line_start_y_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.line.start_y_m, ""),
    WMR_REAL("trajectory", "line_velocity_x_mps", "m/s", 1, -100.0, 100.0, true, trajectory.line.velocity_x_mps, ""),
    WMR_REAL("trajectory", "line_velocity_y_mps", "m/s", 1, -100.0, 100.0, true, trajectory.line.velocity_y_mps, ""),
    WMR_REAL("trajectory", "eight_center_x_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.figure_eight.center_x_m, ""),
    WMR_REAL("trajectory", "eight_center_y_m", "m", 1, -kPosMax_m, kPosMax_m, true, trajectory.figure_eight.center_y_m, ""),
    WMR_REAL("trajectory", "eight_amplitude_x_m", "m", 1, 0.0, kPosMax_m, true, trajectory.figure_eight.amplitude_x_m, "A"),
    WMR_REAL("trajectory", "eight_amplitude_y_m", "m", 1, 0.0, kPosMax_m, true, trajectory.figure_eight.amplitude_y_m, "B"),
    WMR_REAL("trajectory", "eight_omega_radps", "rad/s", 1, -100.0, 100.0, true, trajectory.figure_eight.omega_radps, ""),
    WMR_TEXT("trajectory", "waypoint_file", kPathChars, true, trajectory.waypoint_file, "CSV, relative to this file's folder"),
    WMR_WORD("trajectory", "timing", "timed|cruise", true, trajectory.timing, "timed: t_s,x_m,y_m; cruise: x_m,y_m"),
    WMR_REAL("trajectory", "cruise_speed_mps", "m/s", 1, 1e-3, 100.0, true, trajectory.cruise_speed_mps, "timing = cruise"),
    WMR_REAL("trajectory", "max_accel_mps2", "m/s^2", 1, 1e-3, 100.0, true, trajectory.max_accel_mps2, "timing = cruise"),
    // [security]: not hashed (the loop is the same with and without the MAC; a key path is per machine)
    WMR_WORD("security", "auth", "off|cmac", false, auth, "native: off | cmac (CommandMac 0x203, hal/protocol/secoc.hpp)"),
    WMR_TEXT("security", "key_file", kPathChars, false, key_file, "absolute path: 32 hex digits, mode 0600 (auth = cmac)"),
    // [localisation] the pose source and wheel odometry (firmware/localisation/wheel_odometry.hpp)
    WMR_WORD("localisation", "source", "external|odometry", true, pose_source, "PoseXY/PoseHeading frames or wheel odometry"),
    WMR_REAL("localisation", "initial_x_m", "m", 1, -kPosMax_m, kPosMax_m, true, odometry_initial_x_m, "odometry: x of P_0 at the start"),
    WMR_REAL("localisation", "initial_y_m", "m", 1, -kPosMax_m, kPosMax_m, true, odometry_initial_y_m, "odometry: y of P_0 at the start"),
    WMR_REAL("localisation", "initial_phi_rad", "rad", 1, -100.0, 100.0, true, odometry_initial_phi_rad, "odometry: heading at the start"),
    WMR_INT("localisation", "encoder_counts_per_rev", "counts", 1, 1073741824, true, encoder_counts_per_rev, "native: EncoderTicks per motor revolution"),
    WMR_REAL("localisation", "gear_ratio", "", 1, 1e-3, 1e4, true, odometry_gear_ratio, "native, vesc: motor revolutions per wheel revolution"),
    WMR_INT("localisation", "vesc_pole_pairs", "", 1, 100, true, vesc_pole_pairs, "vesc: motor pole pairs (6 tachometer steps each)"),
    WMR_INT("localisation", "cia402_increments_per_rev", "increments", 1, 1073741824, true, cia402_increments_per_rev, "cia402: 0x6064 per motor revolution"),
    WMR_WORD("localisation", "right_polarity", "normal|inverted", true, right_polarity, "right counter counts down going forwards: inverted"),
    WMR_WORD("localisation", "left_polarity", "normal|inverted", true, left_polarity, "left counter counts down going forwards: inverted"),
};
#undef WMR_REAL
#undef WMR_INT
#undef WMR_WORD
#undef WMR_TEXT
#undef WMR_FIELD_TYPE
// clang-format on

// The field of key k in cfg (offsetof-based; memcpy for the numbers: no aliasing assumptions).
char* field_bytes(RobotConfig& cfg, const KeyDef& k) { return reinterpret_cast<char*>(&cfg) + k.offset; }
const char* field_bytes(const RobotConfig& cfg, const KeyDef& k) {
  return reinterpret_cast<const char*>(&cfg) + k.offset;
}
double get_real(const RobotConfig& cfg, const KeyDef& k, unsigned j) {
  double v = 0.0;
  std::memcpy(&v, field_bytes(cfg, k) + j * sizeof(double), sizeof v);
  return v;
}
void set_real(RobotConfig& cfg, const KeyDef& k, unsigned j, double v) {
  std::memcpy(field_bytes(cfg, k) + j * sizeof(double), &v, sizeof v);
}
template <typename T>
T load_as(const char* p) {
  T v{};
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename T>
void store_as(char* p, T v) {
  std::memcpy(p, &v, sizeof v);
}
long long get_int(const RobotConfig& cfg, const KeyDef& k) {
  const char* p = field_bytes(cfg, k);
  switch (k.field) {
    case FieldKind::kInt32:
      return load_as<int>(p);
    case FieldKind::kInt64:
      return load_as<long long>(p);
    case FieldKind::kUint32:
      return load_as<std::uint32_t>(p);
    case FieldKind::kEnum8:
      return load_as<std::uint8_t>(p);
    case FieldKind::kDouble:
    case FieldKind::kChars:
      break;
  }
  return 0;
}
void set_int(RobotConfig& cfg, const KeyDef& k, long long v) {  // v is within the key's range
  char* p = field_bytes(cfg, k);
  switch (k.field) {
    case FieldKind::kInt32:
      store_as(p, static_cast<int>(v));
      break;
    case FieldKind::kInt64:
      store_as(p, v);
      break;
    case FieldKind::kUint32:
      store_as(p, static_cast<std::uint32_t>(v));
      break;
    case FieldKind::kEnum8:
      store_as(p, static_cast<std::uint8_t>(v));
      break;
    case FieldKind::kDouble:
    case FieldKind::kChars:
      break;
  }
}
char* text_field(RobotConfig& cfg, const KeyDef& k) { return field_bytes(cfg, k); }
const char* text_field(const RobotConfig& cfg, const KeyDef& k) { return field_bytes(cfg, k); }

constexpr std::size_t kKeyCount = sizeof kKeys / sizeof kKeys[0];
static_assert(kKeyCount <= kMaxKeys, "raise kMaxKeys");

// ---------------------------------------------------------------------------------------------------------
// The command-line flags: each one is an alias of exactly one key (firmware/config/options.hpp parses them,
// with the key's type, range and unit from kKeys). A flag's spelling is the key's name with '-' for '_'
// ("--vesc-min-input-V" for vesc_min_input_V); the short names (kShort) are the exceptions, kept because
// every script and README uses them. Checked at compile time: the key exists, a derived flag is spelled
// as its key, no flag or key appears twice.
struct FlagDef {
  char flag[kKeyNameChars + 2];
  char key[kKeySectionChars + kKeyNameChars];  // section.name
  bool short_name;
};
constexpr bool kShort = true;
constexpr bool kDerived = false;
constexpr FlagDef kFlags[] = {
    {"--controller", "controller.kind", kShort},
    {"--nu", "controller.sofbc_nu", kShort},
    {"--command-limit", "controller.command_limit_V", kShort},
    {"--mode", "loop.mode", kShort},
    {"--lockstep-timeout-ms", "loop.lockstep_timeout_ms", kDerived},
    {"--max-lockstep-timeouts", "loop.max_lockstep_timeouts", kDerived},
    {"--pose-stale", "supervisor.pose_stale_cycles", kShort},
    {"--max-speed", "supervisor.max_speed_mps", kShort},
    {"--bus", "bus.interface", kShort},
    {"--right-node-id", "bus.right_node_id", kDerived},
    {"--left-node-id", "bus.left_node_id", kDerived},
    {"--driver-profile", "drivers.profile", kShort},
    {"--vesc-right-id", "drivers.vesc_right_id", kDerived},
    {"--vesc-left-id", "drivers.vesc_left_id", kDerived},
    {"--vesc-nominal-V", "drivers.vesc_nominal_V", kDerived},
    {"--vesc-max-duty", "drivers.vesc_max_duty", kDerived},
    {"--vesc-status-timeout-cycles", "drivers.vesc_status_timeout_cycles", kDerived},
    {"--vesc-min-input-V", "drivers.vesc_min_input_V", kDerived},
    {"--cia402-torque-per-volt-Nm-per-V", "drivers.cia402_torque_per_volt_Nm_per_V", kDerived},
    {"--cia402-gear-ratio", "drivers.cia402_gear_ratio", kDerived},
    {"--cia402-max-torque-permille", "drivers.cia402_max_torque_permille", kDerived},
    {"--pose-source", "localisation.source", kShort},
};
constexpr std::size_t kFlagCount = sizeof kFlags / sizeof kFlags[0];

constexpr bool ce_eq(const char* a, const char* b) {
  while (*a != '\0' && *a == *b) {
    ++a;
    ++b;
  }
  return *a == *b;
}
// The index of "section.name" in kKeys, or -1.
constexpr int ce_find_key(const char* dotted) {
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    const char* p = dotted;
    const char* s = kKeys[i].info.section;
    while (*s != '\0' && *s == *p) {
      ++s;
      ++p;
    }
    if (*s == '\0' && *p == '.' && ce_eq(kKeys[i].info.name, p + 1)) return static_cast<int>(i);
  }
  return -1;
}
// "--" + the key's name with '-' for '_'.
constexpr bool ce_derived(const char* flag, const char* name) {
  if (flag[0] != '-' || flag[1] != '-') return false;
  const char* f = flag + 2;
  for (; *name != '\0'; ++name, ++f) {
    if (*f != (*name == '_' ? '-' : *name)) return false;
  }
  return *f == '\0';
}
consteval bool flags_valid() {
  for (std::size_t i = 0; i < kFlagCount; ++i) {
    const int k = ce_find_key(kFlags[i].key);
    if (k < 0) return false;
    if (!kFlags[i].short_name && !ce_derived(kFlags[i].flag, kKeys[static_cast<std::size_t>(k)].info.name))
      return false;
    for (std::size_t j = i + 1; j < kFlagCount; ++j) {
      if (ce_eq(kFlags[i].flag, kFlags[j].flag) || ce_eq(kFlags[i].key, kFlags[j].key)) return false;
    }
  }
  return true;
}
static_assert(flags_valid(), "kFlags: a flag names no key, is not spelled as its key, or is defined twice");

// Sections the firmware accepts and ignores without an extension.
constexpr const char* kIgnoredSection = "plant";

bool str_eq(const char* a, const char* b) { return std::strcmp(a, b) == 0; }

int find_in_section(const char* section, const char* name) {
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    if (str_eq(kKeys[i].info.section, section) && str_eq(kKeys[i].info.name, name)) return static_cast<int>(i);
  }
  return -1;
}

bool known_section(const char* s) {
  for (const KeyDef& k : kKeys) {
    if (str_eq(k.info.section, s)) return true;
  }
  return false;
}

// Levenshtein distance of two short names (capped at 63 characters: longer names are never near).
std::size_t edit_distance(const char* a, const char* b) {
  constexpr std::size_t kMax = 64;
  const std::size_t na = std::strlen(a) < kMax - 1 ? std::strlen(a) : kMax - 1;
  const std::size_t nb = std::strlen(b) < kMax - 1 ? std::strlen(b) : kMax - 1;
  std::array<std::size_t, kMax> prev{}, cur{};
  for (std::size_t j = 0; j <= nb; ++j) prev[j] = j;
  for (std::size_t i = 1; i <= na; ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= nb; ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      const std::size_t del = prev[j] + 1;
      const std::size_t ins = cur[j - 1] + 1;
      cur[j] = sub < del ? (sub < ins ? sub : ins) : (del < ins ? del : ins);
    }
    prev = cur;
  }
  return prev[nb];
}

// How far a typed key is from a valid one: 1 when one is a prefix of the other ("rate" / "rate_hz": the unit
// suffix left out), else the edit distance.
std::size_t key_distance(const char* typed, const char* valid) {
  const std::size_t nt = std::strlen(typed);
  const std::size_t nv = std::strlen(valid);
  if (nt > 0 && nv > 0 && std::strncmp(typed, valid, nt < nv ? nt : nv) == 0) return nt == nv ? 0 : 1;
  return edit_distance(typed, valid);
}

// A message into a fixed buffer (truncated, never overflowing).
template <typename... Args>
void set_msg(ConfigResult& r, ConfigError e, int line, const char* fmt, Args... args) {
  r.error = e;
  r.line = line;
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
#pragma GCC diagnostic ignored "-Wformat-security"
  std::snprintf(r.message, sizeof r.message, fmt, args...);
#pragma GCC diagnostic pop
}

// Splits `value` into `count` tokens (white space and/or one comma between), each NUL-terminated in `store`.
bool split_values(const char* value, unsigned count, char (&store)[kMessageChars], const char* (&tokens)[4],
                  unsigned& found) {
  std::size_t w = 0;
  found = 0;
  const char* p = value;
  while (*p != '\0') {
    while (*p == ' ' || *p == '\t' || *p == ',') ++p;
    if (*p == '\0') break;
    if (found == count || found == 4) return false;  // too many
    tokens[found++] = store + w;
    while (*p != '\0' && *p != ' ' && *p != '\t' && *p != ',') {
      if (w + 2 >= sizeof store) return false;
      store[w++] = *p++;
    }
    store[w++] = '\0';
  }
  return found == count;
}

// A whole number: decimal (util::parse_int) or 0x/0X and 1..8 hex digits, nothing else around it.
util::NumberError parse_int_or_hex(const char* text, long long min, long long max, long long& out) {
  if (text == nullptr || text[0] != '0' || (text[1] != 'x' && text[1] != 'X'))
    return util::parse_int(text, min, max, out);
  constexpr int kMaxHexDigits = 8;
  long long v = 0;
  int digits = 0;
  for (const char* p = text + 2; *p != '\0'; ++p, ++digits) {
    const char c = *p;
    const int d = c >= '0' && c <= '9'   ? c - '0'
                  : c >= 'a' && c <= 'f' ? c - 'a' + 10
                  : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                         : -1;
    if (d < 0 || digits == kMaxHexDigits) return util::NumberError::kSyntax;
    v = v * 16 + d;
  }
  if (digits == 0) return util::NumberError::kSyntax;
  if (v < min || v > max) return util::NumberError::kOutOfRange;
  out = v;
  return util::NumberError::kOk;
}

// Parse `value` into key i of cfg. `where` names the key in messages. line: for the result.
bool apply_value(RobotConfig& cfg, std::size_t i, const char* value, int line, ConfigResult& r) {
  const KeyDef& k = kKeys[i];
  const KeyInfo& ki = k.info;
  if (value == nullptr || *value == '\0') {
    set_msg(r, ConfigError::kMissingValue, line, "missing value for %s", ki.name);
    return false;
  }
  switch (ki.type) {
    case KeyType::kReal: {
      char store[kMessageChars];
      const char* tokens[4] = {};
      unsigned found = 0;
      if (!split_values(value, ki.count, store, tokens, found)) {
        if (ki.count == 1) {
          set_msg(r, ConfigError::kBadValue, line, "%s: '%s' is not a number (expected a number in [%.10g, %.10g] %s)",
                  ki.name, value, ki.min, ki.max, ki.unit);
        } else {
          set_msg(r, ConfigError::kBadValue, line, "%s: '%s': expected %u numbers in [%.10g, %.10g] %s", ki.name, value,
                  ki.count, ki.min, ki.max, ki.unit);
        }
        return false;
      }
      double parsed[4] = {0.0, 0.0, 0.0, 0.0};
      for (unsigned j = 0; j < ki.count; ++j) {
        const util::NumberError e = util::parse_double(tokens[j], ki.min, ki.max, parsed[j]);
        if (e != util::NumberError::kOk) {
          set_msg(r, e == util::NumberError::kOutOfRange ? ConfigError::kOutOfRange : ConfigError::kBadValue, line,
                  "%s: '%s' %s (expected a number in [%.10g, %.10g] %s)", ki.name, tokens[j], util::to_string(e),
                  ki.min, ki.max, ki.unit);
          return false;
        }
      }
      for (unsigned j = 0; j < ki.count; ++j) set_real(cfg, k, j, parsed[j]);
      return true;
    }
    case KeyType::kInt: {
      long long v = 0;
      // Decimal, or hexadecimal with 0x/0X (node and controller ids as can-utils users write them: 0x0A).
      const util::NumberError e =
          parse_int_or_hex(value, static_cast<long long>(ki.min), static_cast<long long>(ki.max), v);
      if (e != util::NumberError::kOk) {
        set_msg(r, e == util::NumberError::kOutOfRange ? ConfigError::kOutOfRange : ConfigError::kBadValue, line,
                "%s: '%s' %s (expected a whole number in [%.0f, %.0f] %s)", ki.name, value, util::to_string(e), ki.min,
                ki.max, ki.unit);
        return false;
      }
      set_int(cfg, k, v);
      return true;
    }
    case KeyType::kWord: {
      const char* w = ki.words;
      long long idx = 0;
      const std::size_t n = std::strlen(value);
      while (*w != '\0') {
        const char* bar = std::strchr(w, '|');
        const std::size_t len = bar != nullptr ? static_cast<std::size_t>(bar - w) : std::strlen(w);
        if (len == n && std::strncmp(w, value, n) == 0) {
          set_int(cfg, k, idx);
          return true;
        }
        ++idx;
        w += len;
        if (*w == '|') ++w;
      }
      set_msg(r, ConfigError::kBadValue, line, "%s: '%s' is not one of %s", ki.name, value, ki.words);
      return false;
    }
    case KeyType::kText: {
      const std::size_t n = std::strlen(value);
      if (n + 1 > k.text_cap) {
        set_msg(r, ConfigError::kOutOfRange, line, "%s: longer than %zu characters", ki.name, k.text_cap - 1);
        return false;
      }
      std::memcpy(text_field(cfg, k), value, n + 1);
      return true;
    }
  }
  return false;
}

// ---------------------------------------------------------------------------------------------------------
// Parsing state (one load at a time: start-up code), on the caller's stack. The text comes either from
// memory (load_robot_config_text) or from a file descriptor through a small chunk (load_robot_config:
// streamed, never the whole file in RAM).
struct ParseState {
  RobotConfig* cfg = nullptr;
  ConfigExtension* ext = nullptr;
  const char* text = nullptr;  // memory source (nullptr: the file descriptor)
  std::size_t len = 0;
  std::size_t pos = 0;
  int fd = -1;  // file source
  std::size_t chunk_len = 0;
  std::size_t chunk_pos = 0;
  std::size_t file_bytes = 0;  // read so far (the kMaxConfigBytes limit)
  int line = 0;                // the line the reader handed out last (= the one inih is parsing)
  bool seen[kMaxKeys] = {};
  int seen_line[kMaxKeys] = {};
  ConfigResult* result = nullptr;
  char chunk[kConfigReadChunkBytes] = {};
};

bool ext_owns(const ParseState& s, const char* section) {
  return s.ext != nullptr && s.ext->owns_section != nullptr && s.ext->owns_section(s.ext->ctx, section);
}

// The next byte of the text: 1 and c, 0 at the end, -1 after an error (set in the result).
int next_byte(ParseState& s, char& c) {
  if (s.text != nullptr) {
    if (s.pos >= s.len) return 0;
    c = s.text[s.pos++];
    return 1;
  }
  if (s.chunk_pos == s.chunk_len) {
    ssize_t n = 0;
    do {
      n = ::read(s.fd, s.chunk, sizeof s.chunk);
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
      set_msg(*s.result, ConfigError::kUnreadable, 0, "cannot read: %s", std::strerror(errno));
      return -1;
    }
    if (n == 0) return 0;
    s.file_bytes += static_cast<std::size_t>(n);
    if (s.file_bytes > kMaxConfigBytes) {
      set_msg(*s.result, ConfigError::kUnreadable, 0, "larger than %zu bytes, not a configuration file",
              kMaxConfigBytes);
      return -1;
    }
    s.chunk_len = static_cast<std::size_t>(n);
    s.chunk_pos = 0;
  }
  c = s.chunk[s.chunk_pos++];
  return 1;
}

// fgets-style reader over the source: counts lines, rejects over-long lines, NUL bytes and unknown section
// headers (inih calls the handler only for key = value pairs; an empty unknown section would pass unseen).
char* reader(char* str, int num, void* stream) {
  auto& s = *static_cast<ParseState*>(stream);
  if (!s.result->ok()) return nullptr;
  // inih's buffer holds num - 1 characters: the line with its '\n' must fit (ini.h: INI_MAX_LINE 200).
  const std::size_t cap = num > 0 ? static_cast<std::size_t>(num) - 1U : 0U;
  std::size_t n = 0;
  for (;;) {
    char c = '\0';
    const int got = next_byte(s, c);
    if (got < 0) return nullptr;
    if (got == 0) break;
    if (n == 0) ++s.line;  // a line starts
    if (c == '\0') {
      set_msg(*s.result, ConfigError::kUnreadable, 0, "contains NUL bytes, not a text file");
      return nullptr;
    }
    if (num < 3 || n == cap) {
      set_msg(*s.result, ConfigError::kSyntax, s.line, "line longer than %d characters", num - 2);
      return nullptr;
    }
    str[n++] = c;
    if (c == '\n') break;
  }
  if (n == 0) return nullptr;  // the end of the text
  str[n] = '\0';
  // A section header: check it here (with its line).
  const char* p = str;
  while (*p == ' ' || *p == '\t') ++p;
  if (*p == '[') {
    const char* close = std::strchr(p, ']');
    if (close != nullptr) {
      char name[kTextChars] = {};
      const std::size_t nl = static_cast<std::size_t>(close - p - 1);
      if (nl < sizeof name) std::memcpy(name, p + 1, nl);
      if (nl >= sizeof name || (!known_section(name) && !str_eq(name, kIgnoredSection) && !ext_owns(s, name))) {
        set_msg(
            *s.result, ConfigError::kUnknownSection, s.line,
            "unknown section [%s] (sections: robot controller loop supervisor bus drivers trajectory localisation plant security)",
            name);
        return nullptr;
      }
    }
  }
  return str;
}

int handler(void* user, const char* section, const char* name, const char* value) {
  auto& s = *static_cast<ParseState*>(user);
  ConfigResult& r = *s.result;
  if (*section == '\0') {
    set_msg(r, ConfigError::kSyntax, s.line, "key '%s' outside a section (put it under [section])", name);
    return 0;
  }
  if (!known_section(section)) {
    if (ext_owns(s, section)) {
      const char* err = s.ext->apply != nullptr ? s.ext->apply(s.ext->ctx, section, name, value, s.line) : nullptr;
      if (err != nullptr) {
        set_msg(r, *value == '\0' ? ConfigError::kMissingValue : ConfigError::kBadValue, s.line, "%s", err);
        return 0;
      }
      return 1;
    }
    return 1;  // [plant] without an extension: accepted and ignored (host programs' section)
  }
  const int i = find_in_section(section, name);
  if (i < 0) {
    const int elsewhere = find_key(name);
    if (elsewhere >= 0) {
      set_msg(r, ConfigError::kUnknownKey, s.line, "unknown key '%s' in [%s]: it belongs in [%s]", name, section,
              kKeys[elsewhere].info.section);
      return 0;
    }
    std::size_t best = 0;
    std::size_t best_d = static_cast<std::size_t>(-1);
    for (std::size_t j = 0; j < kKeyCount; ++j) {
      // Same section first: a distance in another section counts one more.
      const std::size_t d = key_distance(name, kKeys[j].info.name) + (str_eq(kKeys[j].info.section, section) ? 0 : 1);
      if (d < best_d) {
        best_d = d;
        best = j;
      }
    }
    set_msg(r, ConfigError::kUnknownKey, s.line, "unknown key '%s' in [%s] (nearest valid key: [%s] %s)", name, section,
            kKeys[best].info.section, kKeys[best].info.name);
    return 0;
  }
  const auto idx = static_cast<std::size_t>(i);
  if (s.seen[idx]) {
    set_msg(r, ConfigError::kDuplicateKey, s.line, "duplicate key '%s' in [%s] (first on line %d)", name, section,
            s.seen_line[idx]);
    return 0;
  }
  if (!apply_value(*s.cfg, idx, value, s.line, r)) return 0;
  s.seen[idx] = true;
  s.seen_line[idx] = s.line;
  s.cfg->source[idx] = KeySource{SourceKind::kFile, static_cast<std::uint16_t>(s.line)};
  return 1;
}

// Prefix the message with "NAME:LINE: ".
void prefix_location(ConfigResult& r, const char* name) {
  char tmp[kMessageChars];
  std::snprintf(tmp, sizeof tmp, "%s", r.message);
  std::snprintf(r.message, sizeof r.message, "%s:%d: %s", name, r.line, tmp);
}

// What a wheeled robot plausibly has (warnings only; the key table's ranges are the hard limits). Sources:
// the paper robot (Table II: r 0.15 m, b 0.75 m, n 48, ka1 1.92 N m/V) and common mobile robots (wheels of
// 2-50 cm radius, tracks of 0.1-3 m, gearboxes up to 1:200, 6-60 V batteries).
struct Plausible {
  const char* key;
  double min;
  double max;
  const char* what;
};
constexpr Plausible kPlausible[] = {
    {"wheel_radius_m", 0.02, 0.5, "wheel radius of a wheeled robot"},
    {"half_track_m", 0.05, 1.5, "half the track width"},
    {"axle_offset_m", 0.0, 1.0, "P_C from P_0"},
    {"lookahead_m", 0.01, 2.0, "look-ahead of the output point"},
    {"cia402_gear_ratio", 1.0, 200.0, "gearbox ratio"},
    {"cia402_torque_per_volt_Nm_per_V", 0.05, 20.0, "wheel torque per volt (ka1)"},
    {"vesc_nominal_V", 6.0, 60.0, "battery voltage"},
};

}  // namespace

std::size_t plausibility_warnings(const RobotConfig& cfg, PlausibilityWarning* out, std::size_t cap) {
  if (cfg.plausibility_warnings == 0) return 0;
  std::size_t n = 0;
  for (const Plausible& p : kPlausible) {
    const int i = find_key(p.key);
    if (i < 0) continue;
    const KeyDef& k = kKeys[static_cast<std::size_t>(i)];
    const double v = k.field == FieldKind::kDouble ? get_real(cfg, k, 0) : 0.0;
    if (v >= p.min && v <= p.max) continue;
    if (n < cap) out[n] = PlausibilityWarning{k.info.section, k.info.name, v, p.min, p.max, p.what};
    ++n;
  }
  return n < cap ? n : cap;
}

namespace {

// drivers.profile = cia402: node ids the file does not set default to kCia402RightNode / kCia402LeftNode
// (nodes 1-4 would collide with the project's own frames, firmware/drivers/cia402_profile.hpp check_id_plan).
void cia402_node_defaults(RobotConfig& cfg) {
  const int right = find_key("right_node_id");
  const int left = find_key("left_node_id");
  // Node ids nobody set follow the profile: cia402's defaults, else the native DBC's 1 and 2 (a flag may
  // change the profile after the file).
  const bool cia402 = cfg.driver_profile == DriverProfileKind::kCia402;
  if (cfg.source[right].kind == SourceKind::kDefault) cfg.right_node_id = cia402 ? kCia402RightNode : 1;
  if (cfg.source[left].kind == SourceKind::kDefault) cfg.left_node_id = cia402 ? kCia402LeftNode : 2;
}

// Checks across keys, after the file: the line of the key that decides.
void check_consistency(const RobotConfig& cfg, ConfigResult& r) {
  if (cfg.driver_profile == DriverProfileKind::kNative && (cfg.right_node_id != 1 || cfg.left_node_id != 2)) {
    const int i = find_key(cfg.right_node_id != 1 ? "right_node_id" : "left_node_id");
    set_msg(r, ConfigError::kInconsistent, cfg.source[i].line,
            "drivers.profile = native uses the DBC's fixed ids: right_node_id = 1, left_node_id = 2");
    return;
  }
  if (cfg.driver_profile == DriverProfileKind::kVesc && cfg.vesc_right_id == cfg.vesc_left_id) {
    set_msg(r, ConfigError::kInconsistent, cfg.source[find_key("vesc_left_id")].line,
            "drivers.vesc_right_id and vesc_left_id must differ");
    return;
  }
  if (cfg.driver_profile == DriverProfileKind::kCia402 &&
      (cfg.right_node_id == cfg.left_node_id || cfg.right_node_id <= kCia402LastCollidingNode ||
       cfg.left_node_id <= kCia402LastCollidingNode)) {
    const int i = find_key(cfg.right_node_id <= kCia402LastCollidingNode ? "right_node_id" : "left_node_id");
    set_msg(r, ConfigError::kInconsistent, cfg.source[i].line,
            "drivers.profile = cia402: right_node_id and left_node_id must differ and be in [5, 127]: the "
            "predefined connection set (CiA 301) of nodes 1-4 holds the project's frames (PoseHeading 0x301 = "
            "RPDO2 of node 1, 0x381/0x382 = TPDO3 of nodes 1/2, heartbeats 0x703/0x704 = nodes 3/4)");
    return;
  }
  if (cfg.trajectory.kind == TrajectoryKind::kWaypoints && cfg.trajectory.waypoint_file[0] == '\0') {
    set_msg(r, ConfigError::kInconsistent, cfg.source[find_in_section("trajectory", "kind")].line,
            "trajectory.kind = waypoints needs trajectory.waypoint_file");
  }
}

// waypoint_path = folder of `config_name` + waypoint_file (unless absolute or no file).
void resolve_paths(RobotConfig& cfg, const char* config_name, ConfigResult& r) {
  TrajectorySpec& t = cfg.trajectory;
  if (t.waypoint_file[0] == '\0') {
    t.waypoint_path[0] = '\0';
    return;
  }
  const char* slash = std::strrchr(config_name, '/');
  int n = 0;
  if (t.waypoint_file[0] == '/' || slash == nullptr) {
    n = std::snprintf(t.waypoint_path, sizeof t.waypoint_path, "%s", t.waypoint_file);
  } else {
    n = std::snprintf(t.waypoint_path, sizeof t.waypoint_path, "%.*s/%s", static_cast<int>(slash - config_name),
                      config_name, t.waypoint_file);
  }
  if (n < 0 || static_cast<std::size_t>(n) >= sizeof t.waypoint_path) {
    set_msg(r, ConfigError::kOutOfRange, cfg.source[find_key("waypoint_file")].line,
            "waypoint_file: the resolved path is longer than %zu characters", sizeof t.waypoint_path - 1);
  }
}

char g_inline_comment_prefixes[] = "#;";
char g_start_comment_prefixes[] = "#;";

// inih's runtime settings (Debian's build exposes them as globals): the stack line buffer (no heap), stop
// at the first error, no multi-line values (an indented line is a line of its own), '#' and ';' comments
// at the start of a line and after white space inline, no keys without '='.
void configure_inih() {
  ini_use_stack = true;
  ini_stop_on_first_error = true;
  ini_allow_multiline = false;
  ini_allow_no_value = false;
  ini_allow_inline_comments = true;
  ini_inline_comment_prefixes = g_inline_comment_prefixes;
  ini_start_comment_prefixes = g_start_comment_prefixes;
  ini_allow_bom = true;
}

std::size_t format_real(double v, char* buf, std::size_t cap) {
  for (int prec = 15; prec <= 17; ++prec) {
    const int n = std::snprintf(buf, cap, "%.*g", prec, v);
    if (n < 0 || static_cast<std::size_t>(n) >= cap) return 0;
    if (std::strtod(buf, nullptr) == v || prec == 17) return static_cast<std::size_t>(n);
  }
  return 0;
}

const char* word_at(const char* words, long long idx, std::size_t& len) {
  const char* w = words;
  for (long long i = 0; i < idx && w != nullptr; ++i) {
    w = std::strchr(w, '|');
    if (w != nullptr) ++w;
  }
  if (w == nullptr) {
    len = 1;
    return "?";
  }
  const char* bar = std::strchr(w, '|');
  len = bar != nullptr ? static_cast<std::size_t>(bar - w) : std::strlen(w);
  return w;
}

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int b = 0; b < 8; ++b) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

// The canonical line of key i: "section.key=value\n"; 0 if it does not fit.
std::size_t canonical_line(const RobotConfig& cfg, std::size_t i, char* buf, std::size_t cap) {
  const KeyInfo& ki = kKeys[i].info;
  const int h = std::snprintf(buf, cap, "%s.%s=", ki.section, ki.name);
  if (h < 0 || static_cast<std::size_t>(h) >= cap) return 0;
  const std::size_t v = format_value(cfg, i, buf + h, cap - static_cast<std::size_t>(h));
  const std::size_t n = static_cast<std::size_t>(h) + v;
  if ((v == 0 && ki.type != KeyType::kText) || n + 2 > cap) return 0;
  buf[n] = '\n';
  buf[n + 1] = '\0';
  return n + 1;
}

}  // namespace

// -------------------------------------------------------------------------------------------------------------
RobotConfig RobotConfig::paper(PaperScenario s) {
  RobotConfig c;
  c.sofbc = s == PaperScenario::kFig3 ? control::SofbcGains::paper_fig3() : control::SofbcGains::paper_comparison();
  c.ofbc = control::OfbcGains::paper_scenario1();
  c.geometry = control::RobotGeometry{};
  c.trajectory = TrajectorySpec{};      // Eq. 53 with its default parameters
  constexpr double kTfShort_s = 140.0;  // sim/scenario.cpp default_tf_s
  constexpr double kTfS2_s = 400.0;
  c.duration_s = s == PaperScenario::kS2 ? kTfS2_s : kTfShort_s;
  // [localisation]: odometry starts where the paper's robot starts (Section 4: the [plant] initial pose).
  switch (s) {
    case PaperScenario::kFig3:
      c.odometry_initial_x_m = 15.0;
      c.odometry_initial_y_m = 12.0;
      c.odometry_initial_phi_rad = -std::numbers::pi / 6.0;
      break;
    case PaperScenario::kS1:
      c.odometry_initial_x_m = 50.0;
      c.odometry_initial_y_m = 20.0;
      c.odometry_initial_phi_rad = -std::numbers::pi;
      break;
    case PaperScenario::kS2:
      c.odometry_initial_x_m = 500.0;
      c.odometry_initial_y_m = 100.0;
      c.odometry_initial_phi_rad = -std::numbers::pi;
      break;
  }
  return c;
}

std::int64_t RobotConfig::period_ns() const {
  constexpr double kNsPerS = 1e9;
  return static_cast<std::int64_t>(std::llround(kNsPerS / static_cast<double>(rate_hz)));
}

bool parse_scenario(const char* name, PaperScenario& out) {
  if (name == nullptr) return false;
  if (str_eq(name, "fig3")) {
    out = PaperScenario::kFig3;
  } else if (str_eq(name, "s1")) {
    out = PaperScenario::kS1;
  } else if (str_eq(name, "s2")) {
    out = PaperScenario::kS2;
  } else {
    return false;
  }
  return true;
}

const char* to_string(PaperScenario s) {
  switch (s) {
    case PaperScenario::kFig3:
      return "fig3";
    case PaperScenario::kS1:
      return "s1";
    case PaperScenario::kS2:
      return "s2";
  }
  return "?";
}

const char* to_string(ConfigError e) {
  switch (e) {
    case ConfigError::kOk:
      return "ok";
    case ConfigError::kUnreadable:
      return "unreadable";
    case ConfigError::kSyntax:
      return "syntax";
    case ConfigError::kUnknownSection:
      return "unknown_section";
    case ConfigError::kUnknownKey:
      return "unknown_key";
    case ConfigError::kDuplicateKey:
      return "duplicate_key";
    case ConfigError::kMissingValue:
      return "missing_value";
    case ConfigError::kBadValue:
      return "bad_value";
    case ConfigError::kOutOfRange:
      return "out_of_range";
    case ConfigError::kInconsistent:
      return "inconsistent";
  }
  return "?";
}

std::size_t key_count() { return kKeyCount; }
const KeyInfo& key_info(std::size_t i) { return kKeys[i < kKeyCount ? i : 0].info; }

int find_key(const char* name) {
  if (name == nullptr) return -1;
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    // "kind" exists twice ([controller], [trajectory]): a bare name finds the first; section.key finds either.
    if (str_eq(kKeys[i].info.name, name)) return static_cast<int>(i);
  }
  const char* dot = std::strchr(name, '.');
  if (dot != nullptr) {
    const auto sl = static_cast<std::size_t>(dot - name);
    for (std::size_t i = 0; i < kKeyCount; ++i) {
      if (std::strlen(kKeys[i].info.section) == sl && std::strncmp(kKeys[i].info.section, name, sl) == 0 &&
          str_eq(kKeys[i].info.name, dot + 1)) {
        return static_cast<int>(i);
      }
    }
  }
  return -1;
}

namespace {

// inih over the source in s (memory or file), then the checks across keys. `name` stands for the file.
ConfigResult parse(ParseState& s, const char* name, RobotConfig& out, ConfigExtension* ext) {
  ConfigResult r;
  configure_inih();
  s.cfg = &out;
  s.ext = ext;
  s.result = &r;
  const int rc = ini_parse_stream(reader, &s, handler, &s);
  s.result = nullptr;
  if (r.ok() && rc != 0) {
    // inih's own error (the handler would have set one): a line that is not "key = value" or "[section]".
    set_msg(r, ConfigError::kSyntax, rc > 0 ? rc : 0,
            rc > 0 ? "expected 'key = value' or '[section]'" : "inih could not parse (internal error)");
  }
  if (r.ok()) {
    std::snprintf(out.config_path, sizeof out.config_path, "%s", name);
    resolve_paths(out, name, r);
  }
  if (r.ok()) cia402_node_defaults(out);
  if (r.ok()) check_consistency(out, r);
  if (!r.ok()) prefix_location(r, name);
  return r;
}

}  // namespace

ConfigResult load_robot_config_text(const char* text, std::size_t len, const char* name, RobotConfig& out,
                                    ConfigExtension* ext) {
  ConfigResult r;
  if (len > kMaxConfigBytes) {
    set_msg(r, ConfigError::kUnreadable, 0, "larger than %zu bytes, not a configuration file", kMaxConfigBytes);
    prefix_location(r, name);
    return r;
  }
  if (std::memchr(text, '\0', len) != nullptr) {
    set_msg(r, ConfigError::kUnreadable, 0, "contains NUL bytes, not a text file");
    prefix_location(r, name);
    return r;
  }
  ParseState s;  // on the stack (start-up only)
  s.text = text;
  s.len = len;
  return parse(s, name, out, ext);
}

ConfigResult load_robot_config(const char* path, RobotConfig& out, ConfigExtension* ext) {
  ConfigResult r;
  // Only a regular file (a FIFO would block the start-up: hal/util/regular_file.hpp).
  const util::InputFile in = util::open_regular_file(path);
  if (!in.ok()) {
    if (in.error != 0) {
      set_msg(r, ConfigError::kUnreadable, 0, "cannot read: %s", std::strerror(in.error));
    } else {
      set_msg(r, ConfigError::kUnreadable, 0, "cannot read: %s, not a regular file", in.type);
    }
    prefix_location(r, path);
    return r;
  }
  const int fd = in.fd;
  // Before parsing: a directory or a regular file over the limit is refused as a whole (line 0), as
  // before anything of it is applied. (Other files: the reader counts the bytes.)
  struct stat st {};
  if (::fstat(fd, &st) == 0 && (S_ISDIR(st.st_mode) || (S_ISREG(st.st_mode) && st.st_size >= 0 &&
                                                        static_cast<std::size_t>(st.st_size) > kMaxConfigBytes))) {
    if (S_ISDIR(st.st_mode)) {
      set_msg(r, ConfigError::kUnreadable, 0, "cannot read: %s", std::strerror(EISDIR));
    } else {
      set_msg(r, ConfigError::kUnreadable, 0, "larger than %zu bytes, not a configuration file", kMaxConfigBytes);
    }
    ::close(fd);
    prefix_location(r, path);
    return r;
  }
  ParseState s;  // on the stack (start-up only): the parse state and the read chunk
  s.fd = fd;
  r = parse(s, path, out, ext);
  ::close(fd);
  return r;
}

ConfigResult set_from_flag(RobotConfig& cfg, const char* key, const char* value) {
  ConfigResult r;
  const int i = find_key(key);
  if (i < 0) {
    set_msg(r, ConfigError::kUnknownKey, 0, "unknown key '%s' (keys: configs/README.md, --print-config)", key);
  } else if (apply_value(cfg, static_cast<std::size_t>(i), value, 0, r)) {
    cfg.source[i] = KeySource{SourceKind::kFlag, 0};
    cia402_node_defaults(cfg);  // drivers.profile = cia402 from a flag: the node ids a file would get
    return r;
  }
  return r;  // the message names the key
}

ConfigResult check_keys(const RobotConfig& cfg) {
  ConfigResult r;
  check_consistency(cfg, r);
  return r;
}

bool mark_flag(RobotConfig& cfg, const char* key) {
  const int i = find_key(key);
  if (i < 0) return false;
  cfg.source[i] = KeySource{SourceKind::kFlag, 0};
  return true;
}

ConfigResult controller_config(const RobotConfig& cfg, control::ControllerConfig& out) {
  ConfigResult r;
  control::ControllerConfig c;
  c.kind = cfg.kind;
  c.sofbc = cfg.sofbc;
  c.ofbc = cfg.ofbc;
  c.geometry = cfg.geometry;
  const TrajectorySpec& t = cfg.trajectory;
  switch (t.kind) {
    case TrajectoryKind::kPaper:
      c.trajectory = control::Trajectory::paper(t.paper);
      break;
    case TrajectoryKind::kCircle:
      c.trajectory = control::Trajectory::circle(t.circle);
      break;
    case TrajectoryKind::kLine:
      c.trajectory = control::Trajectory::line(t.line);
      break;
    case TrajectoryKind::kFigureEight:
      c.trajectory = control::Trajectory::figure_eight(t.figure_eight);
      break;
    case TrajectoryKind::kWaypoints: {
      // The waypoint file into the program's one static spline (waypoint_file.hpp).
      control::WaypointSpline& spline = program_waypoint_spline();
      const WaypointFileResult w = load_waypoint_file(t.waypoint_path, t.timing,
                                                      CruiseTiming{t.cruise_speed_mps, t.max_accel_mps2, 0.0}, spline);
      if (!w.ok()) {
        if (w.line > 0) {
          set_msg(r, ConfigError::kBadValue, w.line, "%s:%d: %s", t.waypoint_path, w.line, w.message);
        } else {
          set_msg(r, ConfigError::kUnreadable, 0, "%s: %s", t.waypoint_path, w.message);
        }
        return r;
      }
      c.trajectory = control::Trajectory::waypoints(spline);
      break;
    }
  }
  out = c;
  return r;
}

std::size_t format_value(const RobotConfig& cfg, std::size_t i, char* buf, std::size_t cap) {
  if (i >= kKeyCount || cap == 0) return 0;
  const KeyDef& k = kKeys[i];
  switch (k.info.type) {
    case KeyType::kReal: {
      std::size_t n = 0;
      for (unsigned j = 0; j < k.info.count; ++j) {
        if (j > 0) {
          if (n + 1 >= cap) return 0;
          buf[n++] = ' ';
        }
        const std::size_t m = format_real(get_real(cfg, k, j), buf + n, cap - n);
        if (m == 0) return 0;
        n += m;
      }
      return n;
    }
    case KeyType::kInt: {
      const int n = std::snprintf(buf, cap, "%lld", get_int(cfg, k));
      return n > 0 && static_cast<std::size_t>(n) < cap ? static_cast<std::size_t>(n) : 0;
    }
    case KeyType::kWord: {
      std::size_t len = 0;
      const char* w = word_at(k.info.words, get_int(cfg, k), len);
      const int n = std::snprintf(buf, cap, "%.*s", static_cast<int>(len), w);
      return n > 0 && static_cast<std::size_t>(n) < cap ? static_cast<std::size_t>(n) : 0;
    }
    case KeyType::kText: {
      const char* t = text_field(cfg, k);
      const std::size_t n = std::strlen(t);
      if (n + 1 > cap) return 0;
      std::memcpy(buf, t, n + 1);
      return n;
    }
  }
  return 0;
}

std::uint32_t crc32_ieee(const void* data, std::size_t len, std::uint32_t crc) {
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < len; ++i) crc = kCrcTable[(crc ^ p[i]) & 0xFFU] ^ (crc >> 8);
  return ~crc;
}

std::size_t canonical_text(const RobotConfig& cfg, char* buf, std::size_t cap) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    if (!kKeys[i].info.hashed) continue;
    const std::size_t m = canonical_line(cfg, i, buf + n, cap - n);
    if (m == 0) return 0;
    n += m;
  }
  return n;
}

std::uint32_t fingerprint(const RobotConfig& cfg) {
  std::uint32_t crc = 0;
  char line[kPathChars + 128];
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    if (!kKeys[i].info.hashed) continue;
    const std::size_t m = canonical_line(cfg, i, line, sizeof line);
    crc = crc32_ieee(line, m, crc);
  }
  return crc;
}

bool print_config(const RobotConfig& cfg, std::FILE* out) {
  bool ok = std::fprintf(out,
                         "# effective robot configuration (--print-config): a valid configuration file\n"
                         "# fingerprint 0x%08x (CRC-32 of the hashed keys, firmware/config/robot_config.hpp)\n",
                         fingerprint(cfg)) > 0;
  const char* section = "";
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    const KeyDef& k = kKeys[i];
    const KeyInfo& ki = k.info;
    if (!str_eq(section, ki.section)) {
      section = ki.section;
      ok = std::fprintf(out, "\n[%s]\n", section) > 0 && ok;
    }
    char value[kPathChars + 8];
    const std::size_t n = format_value(cfg, i, value, sizeof value);
    char src[32];
    const KeySource& s = cfg.source[i];
    if (s.kind == SourceKind::kFile) {
      std::snprintf(src, sizeof src, "file:%d", s.line);
    } else {
      std::snprintf(src, sizeof src, "%s", s.kind == SourceKind::kFlag ? "flag" : "default");
    }
    char range[96];
    if (ki.type == KeyType::kReal || ki.type == KeyType::kInt) {
      std::snprintf(range, sizeof range, "%s%s[%.10g, %.10g]%s", ki.unit, *ki.unit != '\0' ? " " : "", ki.min, ki.max,
                    ki.count > 1 ? (ki.count == 2 ? " x2" : " x4") : "");
    } else if (ki.type == KeyType::kWord) {
      std::snprintf(range, sizeof range, "%s", ki.words);
    } else {
      std::snprintf(range, sizeof range, "text");
    }
    // An empty text has no valid "key = value" line: written as a comment (reads back as the default "").
    ok = std::fprintf(out, "%s%s = %.*s   # %s, %s\n", n == 0 && ki.type == KeyType::kText ? "# " : "", ki.name,
                      static_cast<int>(n), value, range, src) > 0 &&
         ok;
  }
  return ok;
}

std::size_t flag_count() { return kFlagCount; }
const char* flag_name(std::size_t i) { return kFlags[i < kFlagCount ? i : 0].flag; }
int flag_key(std::size_t i) { return ce_find_key(kFlags[i < kFlagCount ? i : 0].key); }
bool flag_is_short(std::size_t i) { return kFlags[i < kFlagCount ? i : 0].short_name; }
int find_flag(const char* flag) {
  if (flag == nullptr) return -1;
  for (std::size_t i = 0; i < kFlagCount; ++i) {
    if (str_eq(kFlags[i].flag, flag)) return static_cast<int>(i);
  }
  return -1;
}
std::size_t name_distance(const char* typed, const char* valid) { return key_distance(typed, valid); }
int nearest_key(const char* typed) {
  if (typed == nullptr) return -1;
  const char* dot = std::strchr(typed, '.');
  const char* name = dot != nullptr ? dot + 1 : typed;
  int best = -1;
  std::size_t best_d = 0;
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    const std::size_t d = key_distance(name, kKeys[i].info.name);
    if (best < 0 || d < best_d) {
      best = static_cast<int>(i);
      best_d = d;
    }
  }
  return best;
}

}  // namespace wmr::config
