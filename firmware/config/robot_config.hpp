// The robot configuration: one INI file describing the robot and the mission, read by
// wmr-firmware, wmr-emulator, wmr-sim and wmr-replay --through-firmware alike. configs/README.md
// documents every key; the key table (robot_config.cpp, kKeys) is the single source of the keys, their
// units, ranges and defaults: adding a key is one line there (and the field it writes).
//
//   config::RobotConfig cfg = config::RobotConfig::paper(config::PaperScenario::kS1);  // the defaults
//   const config::ConfigResult r = config::load_robot_config("robot.ini", cfg);         // file over them
//   if (!r.ok()) { std::fprintf(stderr, "%s\n", r.message); return 2; }                // "FILE:LINE: ..."
//   config::mark_flag(cfg, "sofbc_nu");  // after a command-line flag wrote a field: source "flag"
//   control::ControllerConfig cc; config::controller_config(cfg, cc);
//
// Robot code (firmware rules): no heap, no exceptions, no static buffer. The file is STREAMED to inih
// (Debian libinih-dev, the static libinih.a): ini_parse_stream with our line-counting reader, which
// read(2)s the file through a kConfigReadChunkBytes chunk on the loader's stack (the whole parse state,
// ~1.2 KiB, lives on the stack during the load and is gone afterwards) and hands inih one line at a time
// (it also gives every key its line); inih's stack line buffer (ini_use_stack), stop on the first error.
// A directory or a regular file larger than kMaxConfigBytes is refused before parsing. Not re-entrant
// (inih's runtime settings are globals): call it at start-up, from one thread.
//
// Sections the firmware does not know ([plant]: the emulator's and simulator's plant truth, [campaign],
// [perturb] ...) go to a ConfigExtension when one is given; without one, [plant] is accepted and ignored
// (so the same file drives the firmware and the emulator) and any other unknown section is an error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "firmware/control/tracking_controller.hpp"
#include "firmware/supervisor/supervisor.hpp"

namespace wmr::config {

inline constexpr std::size_t kMaxConfigBytes =
    16 * 1024;  // largest configuration file (a limit, not a buffer; the paper files are 3.7 KB)
inline constexpr std::size_t kConfigReadChunkBytes = 512;  // read(2) chunk of the streaming loader (on its stack)
inline constexpr std::size_t kMaxKeys = 128;               // capacity of the key table (static_assert'ed; 90 used)
inline constexpr std::size_t kPathChars = 256;             // paths in the file (waypoint_file), NUL included
inline constexpr std::size_t kTextChars = 64;              // other text values (bus interface), NUL included
inline constexpr std::size_t kMessageChars = 320;          // one error line

inline constexpr int kRateMin_hz = 20;  // supported loop rates [loop] rate_hz (both inclusive)
inline constexpr int kRateMax_hz = 500;

enum class PaperScenario : std::uint8_t { kFig3 = 0, kS1 = 1, kS2 = 2 };
enum class LoopModeSetting : std::uint8_t { kRealtime = 0, kLockstep = 1 };
// Values as drivers::ProfileKind (firmware/drivers/driver_profile.hpp).
enum class DriverProfileKind : std::uint8_t { kNative = 0, kVesc = 1, kCia402 = 2 };
enum class AuthMode : std::uint8_t { kOff = 0, kCmac = 1 };  // [security] auth
enum class TrajectoryKind : std::uint8_t { kPaper = 0, kCircle, kLine, kFigureEight, kWaypoints };
enum class WaypointTiming : std::uint8_t { kTimed = 0, kCruise = 1 };
// Values as localisation::PoseSource / localisation::WheelPolarity (firmware/localisation/wheel_odometry.hpp).
enum class PoseSourceSetting : std::uint8_t { kExternal = 0, kOdometry = 1 };
enum class WheelPolaritySetting : std::uint8_t { kNormal = 0, kInverted = 1 };

// [trajectory]. For kind = waypoints the waypoint file is loaded by firmware/config/waypoint_file.*
// from `waypoint_path` (waypoint_file resolved against the configuration file's folder).
struct TrajectorySpec {
  TrajectoryKind kind = TrajectoryKind::kPaper;
  control::PaperTrajectoryParams paper{};
  control::CircleParams circle{};
  control::LineParams line{};
  control::FigureEightParams figure_eight{};
  char waypoint_file[kPathChars] = {};             // as written in the file (relative to the config file's folder)
  char waypoint_path[kPathChars] = {};             // resolved by load_robot_config (= waypoint_file when absolute)
  WaypointTiming timing = WaypointTiming::kTimed;  // timed: t_s,x_m,y_m; cruise: x_m,y_m + the two below
  double cruise_speed_mps = 0.2;
  double max_accel_mps2 = 0.5;
};

// Where an effective value came from (--print-config).
// cia402 node-id defaults (nodes 1..kCia402LastCollidingNode collide with the project's frames).
inline constexpr long long kCia402RightNode = 5;
inline constexpr long long kCia402LeftNode = 6;
inline constexpr long long kCia402LastCollidingNode = 4;

enum class SourceKind : std::uint8_t { kDefault = 0, kFile = 1, kFlag = 2 };
struct KeySource {
  SourceKind kind = SourceKind::kDefault;
  std::uint16_t line = 0;  // kFile: the line of the file (a file has at most kMaxConfigBytes lines)
};
static_assert(kMaxConfigBytes <= UINT16_MAX, "KeySource::line holds every line number of a file");

struct RobotConfig {
  // [robot] the CONTROLLER's view of the robot: r, b, L (Eq. 49) and d (Table I; the controller does not use d).
  // The plant truth is [plant] r_m/b_m/d_m/L_m, which default to these (see configs/README.md).
  control::RobotGeometry geometry{};
  double axle_offset_m = 0.05;  // d
  // The robot's limits for the waypoint feasibility check (firmware/config/waypoint_file.hpp; 0 = unchecked):
  // the steady-state wheel rim speed at the command limit (steady_state_speed_mps()) and an acceleration.
  double wheel_speed_limit_mps = 0.0;
  double accel_limit_mps2 = 0.0;
  long long plausibility_warnings = 1;  // 1: warn on values outside what a wheeled robot plausibly has
  // [controller]
  control::ControllerKind kind = control::ControllerKind::kSofbc;
  control::SofbcGains sofbc = control::SofbcGains::paper_comparison();
  control::OfbcGains ofbc = control::OfbcGains::paper_scenario1();
  // [loop]
  int rate_hz = 50;  // the controller's dt = 1 / rate_hz everywhere (firmware loop, emulator step, sim)
  LoopModeSetting mode = LoopModeSetting::kRealtime;
  double duration_s = 0.0;  // run length; 0: until stopped (firmware, emulator)
  long long lockstep_timeout_ms = 1000;
  long long max_lockstep_timeouts = 3;
  // [supervisor] stale limits in cycles (they scale with the rate in seconds; see configs/README.md)
  supervisor::SupervisorConfig supervisor{};
  // [supervisor] controller_reset: what a control gap resets (control::ControllerReset; default observer)
  control::ControllerReset controller_reset = control::ControllerReset::kObserver;
  // [bus]
  char bus_interface[kTextChars] = {};  // bus string (hal/can): socketcan:IFACE | udp:GROUP[:PORT] | loopback
  long long right_node_id = 1;
  long long left_node_id = 2;
  // [drivers]
  DriverProfileKind driver_profile = DriverProfileKind::kNative;
  long long vesc_right_id = 1;  // VESC controller ids (0..254; 255 is the VESC broadcast)
  long long vesc_left_id = 2;
  double vesc_nominal_V = 24.0;                  // V_in until the first STATUS_5
  double vesc_max_duty = 0.95;                   // |duty| clamp
  std::uint32_t vesc_status_timeout_cycles = 3;  // status older: driver lost
  double vesc_min_input_V = 18.0;                // undervoltage fault below (0: off)
  double vesc_max_input_V = 30.0;                // V_in above: implausible
  double vesc_vin_step_max_V = 2.0;              // V_in step per STATUS_5 above: implausible
  double vesc_vin_agree_V = 2.0;                 // |V_in right - left| above: fault
  // [security] (hal/protocol/secoc.hpp): authenticated native commands, the per-robot key file.
  AuthMode auth = AuthMode::kOff;
  char key_file[kPathChars] = {};
  // cia402 (firmware/drivers/cia402_profile.hpp): node ids are [bus] right_node_id / left_node_id; with
  // profile = cia402 those the file does not set are kCia402RightNode / kCia402LeftNode.
  double cia402_torque_per_volt_Nm_per_V = 1.92;  // wheel torque per volt of u_a (Table II: ka1)
  double cia402_gear_ratio = 48.0;                // wheel torque / motor torque (Table II: n)
  long long cia402_max_torque_permille = 2000;    // 0x6072, written at start-up
  // [trajectory]
  TrajectorySpec trajectory{};
  // [localisation] where the pose comes from (docs/localisation.md); the rest configures wheel odometry.
  PoseSourceSetting pose_source = PoseSourceSetting::kExternal;
  double odometry_initial_x_m = 0.0;  // P_0 and heading at the first wheel sample
  double odometry_initial_y_m = 0.0;
  double odometry_initial_phi_rad = 0.0;
  long long encoder_counts_per_rev = 4096;     // native: EncoderTicks per motor revolution
  double odometry_gear_ratio = 48.0;           // native, vesc: motor revolutions per wheel revolution
  long long vesc_pole_pairs = 7;               // vesc: tachometer = 6 steps per electrical revolution
  long long cia402_increments_per_rev = 4096;  // cia402: 0x6064 increments per motor revolution
  WheelPolaritySetting right_polarity = WheelPolaritySetting::kNormal;
  WheelPolaritySetting left_polarity = WheelPolaritySetting::kNormal;

  // Where each key's value came from, by key index (key_count() keys in canonical order).
  KeySource source[kMaxKeys] = {};
  char config_path[kPathChars] = {};  // the file loaded last ("" = built-in only)

  // The paper's scenarios (Section 4, runtime/scenario_config.hpp and sim/scenario.cpp): configs/paper/*.ini
  // are these, key for key (tests/config checks it). paper(kS1) is also every program's default.
  [[nodiscard]] static RobotConfig paper(PaperScenario s);
  [[nodiscard]] double period_s() const { return 1.0 / static_cast<double>(rate_hz); }
  [[nodiscard]] std::int64_t period_ns() const;  // round(1e9 / rate_hz)
};

[[nodiscard]] bool parse_scenario(const char* name, PaperScenario& out);  // fig3 | s1 | s2
[[nodiscard]] const char* to_string(PaperScenario s);

enum class ConfigError : std::uint8_t {
  kOk = 0,
  kUnreadable,  // cannot open/read, too large, a directory, NUL bytes
  kSyntax,      // no '=', unterminated section, a line longer than inih's line buffer
  kUnknownSection,
  kUnknownKey,
  kDuplicateKey,
  kMissingValue,
  kBadValue,  // not a number / not finite / not one of the words
  kOutOfRange,
  kInconsistent,  // a combination of keys (e.g. native driver ids)
};
[[nodiscard]] const char* to_string(ConfigError e);

// The outcome of a load. message is the one line to print: "FILE:LINE: what" (LINE 0: the file as a whole).
struct ConfigResult {
  ConfigError error = ConfigError::kOk;
  int line = 0;
  char message[kMessageChars] = {};
  [[nodiscard]] bool ok() const { return error == ConfigError::kOk; }
};

// Sections the firmware does not know, for host programs. owns_section(): true when the extension takes
// that section; apply(): one key of it, returns nullptr when accepted, else the message (without FILE:LINE,
// e.g. "unknown key 'x' in [plant]"; kept valid until the next call). A plain struct of function pointers
// and a context (no std::function in robot code).
struct ConfigExtension {
  void* ctx = nullptr;
  bool (*owns_section)(void* ctx, const char* section) = nullptr;
  const char* (*apply)(void* ctx, const char* section, const char* key, const char* value, int line) = nullptr;
};

// Apply the file at `path` over `out` (keep the defaults you want in `out` first: RobotConfig::paper()).
// On error `out` may be partly written: do not start.
[[nodiscard]] ConfigResult load_robot_config(const char* path, RobotConfig& out, ConfigExtension* ext = nullptr);
// The same from text in memory (tests; `name` stands for the file in messages). len <= kMaxConfigBytes.
[[nodiscard]] ConfigResult load_robot_config_text(const char* text, std::size_t len, const char* name, RobotConfig& out,
                                                  ConfigExtension* ext = nullptr);

// One key from a command line (e.g. --set sofbc_nu=0.1): the same parsing and ranges as in a file, source flag.
// The message is "flag KEY: what".
[[nodiscard]] ConfigResult set_from_flag(RobotConfig& cfg, const char* key, const char* value);
// The checks across keys (e.g. native driver ids) that a file gets, for a configuration after its flags.
[[nodiscard]] ConfigResult check_keys(const RobotConfig& cfg);
// A flag wrote the field of `key` directly: mark its source "flag". False for an unknown key.
bool mark_flag(RobotConfig& cfg, const char* key);

// Plausibility (warnings, not errors): a value inside its key's range but outside what a wheeled robot
// plausibly has (a wheel radius of 8.25 m is a centimetre slip). [robot] plausibility_warnings = 0 silences.
struct PlausibilityWarning {
  const char* section = "";  // the key's section and name (the key table's texts)
  const char* key = "";
  double value = 0.0;
  double plausible_min = 0.0;
  double plausible_max = 0.0;
  const char* what = "";  // why this range
};
inline constexpr std::size_t kMaxPlausibilityWarnings = 16;
// The warnings for cfg (at most cap); the count written.
[[nodiscard]] std::size_t plausibility_warnings(const RobotConfig& cfg, PlausibilityWarning* out, std::size_t cap);

// The configuration as the controller, the supervisor and the loop take it. controller_config() fails for a
// trajectory it cannot build (waypoints: a file that does not load) with a message in `res`.
[[nodiscard]] ConfigResult controller_config(const RobotConfig& cfg, control::ControllerConfig& out);

// Fingerprint: CRC-32 (IEEE 802.3, reflected 0xEDB88320, init and final xor 0xFFFFFFFF; = zlib.crc32) of the
// canonical text: one line "section.key=value\n" per hashed key in key-table order, values as --print-config
// writes them (reals: the shortest of %.15g/%.16g/%.17g that reads back exactly; vectors space-separated).
// Hashed: every key that changes what the robot does. Not hashed (how a run is started, may differ between
// the processes of one run): loop.mode, loop.duration_s, loop.lockstep_timeout_ms, loop.max_lockstep_timeouts,
// bus.interface. Sections of extensions ([plant]) are not hashed: the firmware cannot see them.
[[nodiscard]] std::uint32_t fingerprint(const RobotConfig& cfg);
// The canonical text itself (for tests); returns its length, or 0 if cap is too small.
std::size_t canonical_text(const RobotConfig& cfg, char* buf, std::size_t cap);
[[nodiscard]] std::uint32_t crc32_ieee(const void* data, std::size_t len, std::uint32_t crc = 0);

// --print-config: the effective configuration as a valid configuration file (sections, every key, its value)
// with unit, range and source as a comment: "key = value  # unit [min, max], default | file:LINE | flag".
// Returns false if a write failed.
bool print_config(const RobotConfig& cfg, std::FILE* out);

// The key table, for documentation and tests. Its texts are char arrays (NUL-terminated), not pointers:
// the table has no relocations and stays in .rodata (static RAM: 0 bytes). A longer text in the table is
// a compile error ("initializer-string for array of chars is too long"): raise the size here.
enum class KeyType : std::uint8_t { kReal, kInt, kWord, kText };
inline constexpr std::size_t kKeySectionChars = 16;  // "localisation" and its NUL fit
inline constexpr std::size_t kKeyNameChars = 32;
inline constexpr std::size_t kKeyUnitChars = 12;
inline constexpr std::size_t kKeyWordsChars = 48;
inline constexpr std::size_t kKeyHelpChars = 96;
struct KeyInfo {
  char section[kKeySectionChars];
  char name[kKeyNameChars];
  char unit[kKeyUnitChars];
  KeyType type;
  unsigned count;              // values (vectors: 2 or 4, space- or comma-separated)
  double min, max;             // range of every value (kReal, kInt)
  char words[kKeyWordsChars];  // kWord: the accepted words, '|'-separated ("" otherwise)
  bool hashed;
  char help[kKeyHelpChars];
};
[[nodiscard]] std::size_t key_count();
[[nodiscard]] const KeyInfo& key_info(std::size_t i);
[[nodiscard]] int find_key(const char* name);  // index or -1
// The value of key i as --print-config writes it; returns the length (0 if cap is too small).
std::size_t format_value(const RobotConfig& cfg, std::size_t i, char* buf, std::size_t cap);

// The command-line flags of the robot configuration: each is an alias of exactly one key (key_info(flag_key(i))
// gives its type, unit, range and help). Spelled as the key with '-' for '_', except the short names
// (flag_is_short: --nu, --command-limit, --driver-profile ...). firmware/config/options.hpp parses them.
[[nodiscard]] std::size_t flag_count();
[[nodiscard]] const char* flag_name(std::size_t i);  // "--vesc-min-input-V"
[[nodiscard]] int flag_key(std::size_t i);           // its key's index
[[nodiscard]] bool flag_is_short(std::size_t i);
[[nodiscard]] int find_flag(const char* flag);  // index or -1
// How far a typed name is from a valid one (1: a prefix, else the edit distance): nearest-name messages.
[[nodiscard]] std::size_t name_distance(const char* typed, const char* valid);
// The key nearest to a typed one ("section.key" or "key"), or -1 (an empty table).
[[nodiscard]] int nearest_key(const char* typed);

}  // namespace wmr::config
