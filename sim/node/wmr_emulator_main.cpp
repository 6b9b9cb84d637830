// wmr-emulator: the plant (sim::Plant) behind the CAN protocol: two motor drivers and a localisation
// node (emulator_node.hpp), on any bus of the hal factory.
//
//   wmr-emulator --bus SPEC [--mode lockstep|realtime] [--scenario fig3|s1|s2] [--tf SECONDS]
//                [--seed N] [--noise SIGMA] [--integrator rk4|euler] [--step S] [--config FILE] [--plant-config FILE]
//                [--print-config] [--check-config]
//                [--set key=value]... [--mismatch PCT] [--log plant.csv] [--initial-pose X,Y,PHI]
//                [--pose-stop T] [--pose-resume T] [--estop-at T] [--reset-at T]
//                [--fault-at T] [--fault-clear T] [--fault-bits N] [--fault-driver 1|2|3]
//                [--watchdog-ms N] [--idle-timeout S] [--quiet]
// Lockstep: answers each Sync for round(tf/dt) steps, then exits. Realtime: runs for tf seconds of its
// own clock (or until SIGINT/SIGTERM). The plant options (seed, noise, ...) mean what they mean for wmr-sim.
// --config FILE: the robot configuration of wmr-firmware (configs/README.md) with its [plant] section; the
// period is 1 / [loop] rate_hz (one period of plant integration per Sync), the run length [loop] duration_s
// (--tf overrides), the mode --mode, else [loop] mode when the file sets it, else lockstep. A firmware
// ConfigFingerprint (0x382) that differs from this configuration's is warned about (stderr, once) and counted.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "firmware/config/localisation_config.hpp"
#include "firmware/config/options.hpp"
#include "hal/can/bus_factory.hpp"
#include "hal/can/spin_wait.hpp"
#include "hal/clock/clock.hpp"
#include "hal/util/exit_status.hpp"
#include "hal/util/same_file.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "sim/config.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/robot_config_host.hpp"
#include "sim/scenario.hpp"

namespace {
using namespace wmr;
using sim::Vec3;
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

// Documented ranges (--help).
constexpr double kMinTfS = 0.02;
constexpr double kMaxTfS = 3600.0;          // rows are kept in memory for the end-of-run summary
constexpr double kMaxEventTimeS = kMaxTfS;  // --pose-stop ... --fault-clear
constexpr double kMinWatchdogMs = 1.0;
constexpr double kMaxWatchdogMs = 10'000.0;
constexpr double kMinIdleTimeoutS = 0.1;
constexpr double kMaxIdleTimeoutS = 86'400.0;
constexpr double kMaxPoseXY_m = 1e6;
constexpr double kMaxPosePhi_rad = 1e3;
constexpr long long kLockstepSpinMaxUs = wmr::hal::kMaxLockstepSpin_ns / 1000;  // 10 ms
constexpr long long kLockstepSpinDefaultUs = wmr::hal::kLockstepSpinDefault_us;

// The command line: program options here (the plant's and the emulated nodes'), the robot keys and the
// [plant] flags in `keys` (applied over the files in command-line order, sim/robot_config_host.hpp).
struct Args {
  const char* scenario = "s1";
  const char* config_file = "";
  const char* plant_config_file = "";
  const char* log_path = "";
  const char* stats_path = "";
  bool print_config = false;
  bool check_config = false;
  double tf = -1.0;
  bool quiet = false;
  bool no_localisation = false;
  bool dump_od = false;
  Vec3 initial_pose = Vec3::Zero();
  bool have_initial_pose = false;
  long long lockstep_spin_us = kLockstepSpinDefaultUs;
  double watchdog_ms = -1.0;
  double vesc_timeout_ms = -1.0;
  int pose_out_port = 0;  // --pose-out udp:PORT (0: none)
  long long fault_bits = wmr::hal::protocol::kFaultOvercurrent;
  long long fault_driver = 2;
  long long applied_offset_driver = 1;
  sim::node::EmulatorOptions eo;
  wmr::cli::KeyArgs keys;
};

// "0x..." in [lo, hi] (strict: whole token, 1..8 hex digits).
bool parse_hex(const char* prog, const char* opt, const std::string& h, unsigned long long lo, unsigned long long hi,
               unsigned long long& v) {
  v = 0;
  bool ok = h.size() > 2 && h.size() <= 10 && h[0] == '0' && (h[1] == 'x' || h[1] == 'X');
  for (std::size_t j = 2; ok && j < h.size(); ++j) {
    const char ch = h[j];
    const int d = ch >= '0' && ch <= '9'   ? ch - '0'
                  : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10
                  : ch >= 'A' && ch <= 'F' ? ch - 'A' + 10
                                           : -1;
    ok = d >= 0;
    v = v * 16U + static_cast<unsigned>(d < 0 ? 0 : d);
  }
  if (!ok || v < lo || v > hi) {
    std::fprintf(stderr, "%s: %s: '%s' is not a hex number 0x... in [0x%llX, 0x%llX]\n", prog, opt, h.c_str(), lo, hi);
    return false;
  }
  return true;
}
bool parse_wheel(const char* prog, const char* opt, const std::string& w, int& wheel) {
  if (sim::drivers::parse_wheel(w, wheel)) return true;
  std::fprintf(stderr, "%s: %s: '%s' is not a drive (R or L)\n", prog, opt, w.c_str());
  return false;
}
// "W@REST": the wheel and REST.
bool parse_at(const char* prog, const char* opt, const std::string& v, int& wheel, std::string& rest) {
  const auto at = v.find('@');
  if (at == std::string::npos) {
    std::fprintf(stderr, "%s: %s: '%s' is not W@T (W = R|L)\n", prog, opt, v.c_str());
    return false;
  }
  rest = v.substr(at + 1);
  return parse_wheel(prog, opt, v.substr(0, at), wheel);
}
bool seconds(const char* prog, const char* opt, const std::string& t, double& out) {
  return wmr::util::take_double(prog, opt, t.c_str(), 0.0, kMaxEventTimeS, out);
}

// The options whose value is more than one number: the cia402 drives' injections (W = R|L; W@T; W@T:0xCODE;
// W@0xIIII:SS:0xCODE), the initial pose, the counters' polarity, --pose-out.
bool take_option(void* ctx, const char* prog, const char* opt, const char* value) {
  using namespace wmr;
  Args& a = *static_cast<Args*>(ctx);
  sim::node::EmulatorOptions& eo = a.eo;
  const std::string o = opt;
  const std::string v = value != nullptr ? value : "";
  std::string rest;
  int w = 0;
  if (o == "--inject-drive-fault") {
    if (!parse_at(prog, opt, v, w, rest)) return false;
    const auto colon = rest.find(':');
    if (colon == std::string::npos) {
      std::fprintf(stderr, "%s: %s: '%s' is not W@T:CODE\n", prog, opt, rest.c_str());
      return false;
    }
    unsigned long long code = 0;
    if (!seconds(prog, opt, rest.substr(0, colon), eo.cia402.drive[w].fault_at_s) ||
        !parse_hex(prog, opt, rest.substr(colon + 1), 1, 0xFFFF, code)) {
      return false;
    }
    eo.cia402.drive[w].fault_code = static_cast<std::uint16_t>(code);
    return true;
  }
  if (o == "--drive-fault-at-start") {
    const auto colon = v.find(':');
    if (!parse_wheel(prog, opt, v.substr(0, colon), w)) return false;
    eo.cia402.drive[w].fault_at_start = true;
    if (colon != std::string::npos) {
      unsigned long long code = 0;
      if (!parse_hex(prog, opt, v.substr(colon + 1), 1, 0xFFFF, code)) return false;
      eo.cia402.drive[w].start_fault_code = static_cast<std::uint16_t>(code);
    }
    return true;
  }
  if (o == "--drive-never-boot") {
    if (!parse_wheel(prog, opt, v, w)) return false;
    eo.cia402.drive[w].never_boot = true;
    return true;
  }
  if (o == "--drive-sdo-abort") {
    if (!parse_at(prog, opt, v, w, rest)) return false;
    const auto c1 = rest.find(':');
    const auto c2 = c1 == std::string::npos ? std::string::npos : rest.find(':', c1 + 1);
    if (c2 == std::string::npos) {
      std::fprintf(stderr, "%s: %s: '%s' is not W@0xIIII:SS:0xCODE\n", prog, opt, rest.c_str());
      return false;
    }
    long long sub = 0;
    unsigned long long index = 0;
    unsigned long long code = 0;
    if (!util::take_int(prog, "--drive-sdo-abort SS", rest.substr(c1 + 1, c2 - c1 - 1).c_str(), 0, 255, sub) ||
        !parse_hex(prog, opt, rest.substr(0, c1), 0, 0xFFFF, index) ||
        !parse_hex(prog, opt, rest.substr(c2 + 1), 1, 0xFFFFFFFFULL, code)) {
      return false;
    }
    eo.cia402.drive[w].sdo_abort = sim::drivers::SdoAbortInjection{
        true, static_cast<std::uint16_t>(index), static_cast<std::uint8_t>(sub), static_cast<std::uint32_t>(code)};
    return true;
  }
  if (o == "--drive-heartbeat-stop" || o == "--drive-quick-stop") {
    if (!parse_at(prog, opt, v, w, rest)) return false;
    return seconds(
        prog, opt, rest,
        o == "--drive-quick-stop" ? eo.cia402.drive[w].quick_stop_at_s : eo.cia402.drive[w].heartbeat_stop_s);
  }
  if (o == "--drive-late") {
    // W@EVERY[:BY]: every EVERY-th SYNC drive W's TPDOs carry the values of BY SYNCs earlier (default 1).
    if (!parse_at(prog, opt, v, w, rest)) return false;
    const auto colon = rest.find(':');
    long long every = 0;
    long long by = 1;
    if (!util::take_int(prog, "--drive-late EVERY", rest.substr(0, colon).c_str(), 1, 1000000, every) ||
        (colon != std::string::npos && !util::take_int(prog, "--drive-late BY", rest.substr(colon + 1).c_str(), 1,
                                                       sim::drivers::kMaxLateSyncs, by))) {
      return false;
    }
    eo.cia402.drive[w].late_every_syncs = static_cast<std::uint32_t>(every);
    eo.cia402.drive[w].late_by_syncs = static_cast<std::uint32_t>(by);
    return true;
  }
  if (o == "--initial-pose") {
    const auto c1 = v.find(',');
    const auto c2 = c1 == std::string::npos ? std::string::npos : v.find(',', c1 + 1);
    if (c2 == std::string::npos || v.find(',', c2 + 1) != std::string::npos) {
      std::fprintf(stderr, "%s: --initial-pose: '%s' is not X,Y,PHI\n", prog, v.c_str());
      return false;
    }
    const std::string xs = v.substr(0, c1), ys = v.substr(c1 + 1, c2 - c1 - 1), ps = v.substr(c2 + 1);
    double x = 0, y = 0, phi = 0;
    if (!util::take_double(prog, "--initial-pose X", xs.c_str(), -kMaxPoseXY_m, kMaxPoseXY_m, x) ||
        !util::take_double(prog, "--initial-pose Y", ys.c_str(), -kMaxPoseXY_m, kMaxPoseXY_m, y) ||
        !util::take_double(prog, "--initial-pose PHI", ps.c_str(), -kMaxPosePhi_rad, kMaxPosePhi_rad, phi)) {
      return false;
    }
    a.initial_pose = Vec3{x, y, phi};
    a.have_initial_pose = true;
    return true;
  }
  if (o == "--counter-inverted") {
    if (v != "R" && v != "L" && v != "RL") {
      std::fprintf(stderr, "%s: --counter-inverted: R, L or RL (got '%s')\n", prog, v.c_str());
      return false;
    }
    eo.counter_inverted = {v.find('R') != std::string::npos, v.find('L') != std::string::npos};
    return true;
  }
  if (o == "--pose-out") {
    long long port = 0;
    if (v.rfind("udp:", 0) != 0 || util::parse_int(v.c_str() + 4, 1, 65535, port) != util::NumberError::kOk) {
      std::fprintf(stderr, "%s: --pose-out: '%s' is not udp:PORT with PORT in [1, 65535]\n", prog, v.c_str());
      return false;
    }
    a.pose_out_port = static_cast<int>(port);
    return true;
  }
  return false;
}

constexpr const char* kSynopsis =
    "wmr-emulator --bus SPEC [--config FILE | --scenario fig3|s1|s2] [options] [KEY FLAGS] [--set KEY=VALUE]...\n"
    "  Lockstep: answers each Sync for round(tf/dt) steps, then exits; realtime: runs tf s of its own clock.\n"
    "  Precedence: scenario < --config < --plant-config < flags (each flag only its key). Exit 2: usage error.\n"
    "  The log (--log) is written while running (flushed every second of plant time and at every fault transition).";

// The option table (pointers into `a`); one definition for parsing and --help.
#define WMR_EMULATOR_OPTIONS(a)                                                                                        \
  {                                                                                                                    \
    cli::Option::text("--config", "FILE", &(a).config_file,                                                            \
                      "robot configuration (configs/README.md), [plant] included"),                                    \
        cli::Option::text("--scenario", "NAME", &(a).scenario,                                                         \
                          "fig3 | s1 | s2: the built-in defaults (= configs/paper/NAME.ini)"),                         \
        cli::Option::text("--plant-config", "FILE", &(a).plant_config_file,                                            \
                          "plant keys only (sim/paper_defaults.cfg format)"),                                          \
        cli::Option::flag("--print-config", &(a).print_config, "the effective configuration (with sources) and exit"), \
        cli::Option::flag("--check-config", &(a).check_config, "validate, print the fingerprint and exit"),            \
        cli::Option::real("--tf", "S", kMinTfS, kMaxTfS, &(a).tf, "run length ([loop] duration_s)"),                   \
        cli::Option::key_alias("--seed", "N", "seed", "= --set seed: noise seed, in [0, 2^64-1]"),                     \
        cli::Option::key_alias("--noise", "SIGMA_M", "noise_sigma_m",                                                  \
                               "= --set noise_sigma_m: pose noise, in [0, 1000] m"),                                   \
        cli::Option::key_alias("--integrator", "rk4|euler", "integrator", "= --set integrator"),                       \
        cli::Option::key_alias("--step", "S", "step_s", "= --set step_s: integration step, in [1e-06, 0.02] s"),       \
        cli::Option::key_alias("--mismatch", "PCT", "mismatch_pct",                                                    \
                               "= --set mismatch_pct: dynamics mismatch, in [-99, 1000]"),                             \
        cli::Option::text("--log", "FILE", &(a).log_path, "the plant's truth per period (CSV)"),                       \
        cli::Option::text("--stats", "FILE", &(a).stats_path, "the emulator's counters (JSON)"),                       \
        cli::Option::custom("--initial-pose", "X,Y,PHI", take_option, &(a),                                            \
                            "X, Y in [-1e6, 1e6] m, PHI in [-1e3, 1e3] rad"),                                          \
        cli::Option::real("--pose-stop", "T", 0.0, kMaxEventTimeS, &(a).eo.pose_stop_s,                                \
                          "the localisation node stops at T s"),                                                       \
        cli::Option::real("--pose-resume", "T", 0.0, kMaxEventTimeS, &(a).eo.pose_resume_s, "and resumes at T s"),     \
        cli::Option::real("--estop-at", "T", 0.0, kMaxEventTimeS, &(a).eo.estop_at_s, "EStop at T s"),                 \
        cli::Option::real("--reset-at", "T", 0.0, kMaxEventTimeS, &(a).eo.reset_at_s,                                  \
                          "reset (challenge answered) at T s"),                                                        \
        cli::Option::real("--fault-at", "T", 0.0, kMaxEventTimeS, &(a).eo.fault_at_s, "driver fault bits from T s"),   \
        cli::Option::real("--fault-clear", "T", 0.0, kMaxEventTimeS, &(a).eo.fault_clear_s, "until T s"),              \
        cli::Option::integer("--fault-bits", "N", 0, 255, &(a).fault_bits, "the fault bits"),                          \
        cli::Option::integer("--fault-driver", "1|2|3", 1, 3, &(a).fault_driver, "1 right, 2 left, 3 both"),           \
        cli::Option::real("--watchdog-ms", "N", kMinWatchdogMs, kMaxWatchdogMs, &(a).watchdog_ms,                      \
                          "the drivers' command watchdog"),                                                            \
        cli::Option::real("--idle-timeout", "S", kMinIdleTimeoutS, kMaxIdleTimeoutS, &(a).eo.idle_timeout_s,           \
                          "exit 1 after S s without a Sync"),                                                          \
        cli::Option::flag("--quiet", &(a).quiet, "no summary"),                                                        \
        cli::Option::real("--applied-offset", "V", -48.0, 48.0, &(a).eo.applied_offset_V,                              \
                          "a broken output stage: applied = commanded + V"),                                           \
        cli::Option::real("--applied-offset-at", "T", 0.0, 1e6, &(a).eo.applied_offset_at_s, "from T s"),              \
        cli::Option::integer("--applied-offset-driver", "1|2|3", 1, 3, &(a).applied_offset_driver,                     \
                             "1 right, 2 left, 3 both"),                                                               \
        cli::Option::integer("--lockstep-spin-us", "N", 0, kLockstepSpinMaxUs, &(a).lockstep_spin_us,                  \
                             "lockstep: poll up to N us before blocking (0: block at once; default 100)"),             \
        cli::Option::flag("--no-localisation", &(a).no_localisation,                                                   \
                          "no localisation node: no PoseXY/PoseHeading, no heartbeat 0x703 (docs/localisation.md)"),   \
        cli::Option::custom("--counter-inverted", "R|L|RL", take_option, &(a),                                         \
                            "that driver's position counter counts down going forwards ([localisation] *_polarity)"),  \
        cli::Option::custom("--pose-out", "udp:PORT", take_option, &(a),                                               \
                            "each measurement as 't x0 y0 phi' in a UDP datagram to 127.0.0.1:PORT"),                  \
        cli::Option::custom("--inject-drive-fault", "W@T:CODE", take_option, &(a),                                     \
                            "cia402 drive W (R|L) faults at T s with EMCY error code CODE (0x0001..0xFFFF)"),          \
        cli::Option::custom("--drive-fault-at-start", "W[:CODE]", take_option, &(a),                                   \
                            "drive W is in Fault from power-on (default code 0x5530)"),                                \
        cli::Option::custom("--drive-never-boot", "W", take_option, &(a),                                              \
                            "drive W stays silent (no boot-up, heartbeat, SDO)"),                                      \
        cli::Option::custom("--drive-sdo-abort", "W@0xIIII:SS:0xCODE", take_option, &(a),                              \
                            "drive W aborts the first SDO to object IIII sub SS with CODE"),                           \
        cli::Option::custom("--drive-heartbeat-stop", "W@T", take_option, &(a),                                        \
                            "drive W's heartbeat goes silent at T s"),                                                 \
        cli::Option::custom("--drive-quick-stop", "W@T", take_option, &(a), "drive W's quick-stop input at T s"),      \
        cli::Option::custom("--drive-late", "W@N[:B]", take_option, &(a),                                              \
                            "every N-th SYNC drive W answers B SYNCs late (B in [1, 4], default 1)"),                  \
        cli::Option::flag("--dump-od", &(a).dump_od,                                                                   \
                          "print the CiA 402 drive's object dictionary (right drive), exit 0"),                        \
        cli::Option::real("--vesc-own-max-duty", "D", 0.01, 1.0, &(a).eo.vesc.max_duty,                                \
                          "the emulated VESCs' own duty limit (default 0.95; the firmware's clamp: --vesc-max-duty)"), \
        cli::Option::real("--vesc-timeout-ms", "N", 1.0, 60000.0, &(a).vesc_timeout_ms,                                \
                          "VESC command timeout (default 500)"),                                                       \
        cli::Option::real("--vesc-status-rate-hz", "F", 1.0, 1000.0, &(a).eo.vesc.status_rate_hz,                      \
                          "real time: VESC status rate (default 50; lockstep: every Sync)"),                           \
        cli::Option::real("--battery-V", "V", 1.0, 100.0, &(a).eo.vesc.battery_V, "battery voltage V0 (default 24)"),  \
        cli::Option::real("--battery-drain-V-per-s", "X", 0.0, 10.0, &(a).eo.vesc.drain_V_per_s,                       \
                          "battery sag over time (default 0)"),                                                        \
        cli::Option::real("--battery-R-ohm", "R", 0.0, 10.0, &(a).eo.vesc.internal_resistance_ohm,                     \
                          "battery internal resistance (default 0)"),                                                  \
  }

void usage() {
  using namespace wmr;
  static Args a;
  const cli::Option opts[] = WMR_EMULATOR_OPTIONS(a);
  cli::print_usage(stdout, kSynopsis, opts);
  std::printf("  SPEC: %s\n", wmr::hal::kBusSpecHelp);
}
}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-emulator");
  using namespace wmr;
  constexpr const char* kProg = "wmr-emulator";
  // parse -> configure -> run.
  static Args args;
  args.eo.lockstep_spin_ns = kLockstepSpinDefaultUs * 1000;
  {
    const cli::Option opts[] = WMR_EMULATOR_OPTIONS(args);
    switch (cli::parse(kProg, argc, argv, opts, args.keys)) {
      case cli::Status::kOk:
        break;
      case cli::Status::kHelp:
        usage();
        return util::kExitOk;
      case cli::Status::kUsage:
        return util::kExitUsage;
    }
  }
  sim::node::EmulatorOptions& eo = args.eo;
  eo.lockstep_spin_ns = args.lockstep_spin_us * 1000;
  eo.fault_bits = static_cast<std::uint8_t>(args.fault_bits);
  eo.fault_driver = static_cast<int>(args.fault_driver);
  eo.applied_offset_driver = static_cast<int>(args.applied_offset_driver);
  if (args.watchdog_ms > 0.0) eo.watchdog_s = args.watchdog_ms * 1e-3;
  if (args.vesc_timeout_ms > 0.0) eo.vesc.timeout_s = args.vesc_timeout_ms * 1e-3;
  if (args.no_localisation) eo.localisation = false;
  std::string mode, log_path = args.log_path, stats_path = args.stats_path, bus_spec;
  const std::string scenario_name = args.scenario, config_file = args.config_file;
  const bool print_config = args.print_config, check_config = args.check_config, quiet = args.quiet;
  const double tf = args.tf;
  const int pose_out_port = args.pose_out_port;
  // The key flags, --set and the [plant] flags, in command-line order (robot keys and [plant] keys alike).
  std::vector<sim::ConfigOverride> overrides;
  if (!sim::key_overrides(kProg, args.keys, overrides)) return util::kExitUsage;
  // The configuration: scenario < --config < --plant-config < flags (sim/robot_config_host.hpp).
  sim::HostConfig hc;
  if (const int rc =
          sim::HostConfig::from_sources(kProg, scenario_name, config_file, args.plant_config_file, overrides, hc);
      rc != 0) {
    return rc;
  }
  if (args.have_initial_pose) {
    hc.initial_pose = args.initial_pose;
    for (const char* k : {"x0_m", "y0_m", "phi0_rad"}) hc.plant_source[k] = "flag";
  }
  if (tf > 0.0) {
    hc.robot.duration_s = tf;
    config::mark_flag(hc.robot, "duration_s");
  }
  if (mode.empty()) {
    const bool file_sets_mode = hc.robot.source[config::find_key("loop.mode")].kind != config::SourceKind::kDefault;
    mode = file_sets_mode && hc.robot.mode == config::LoopModeSetting::kRealtime ? "realtime" : "lockstep";
  }
  hc.finalize();
  // The drivers impersonated: the configuration's [drivers] (the key flags wrote their keys only).
  eo.driver_profile = config::profile_kind(hc.robot);
  eo.vesc.ids = {static_cast<std::uint8_t>(hc.robot.vesc_right_id), static_cast<std::uint8_t>(hc.robot.vesc_left_id)};
  // [security] auth = cmac: the drivers verify every command pair's CommandMac with the robot's key.
  if (hc.robot.auth == config::AuthMode::kCmac) {
    if (eo.driver_profile != drivers::ProfileKind::kNative) {
      std::fprintf(stderr, "wmr-emulator: [security] auth = cmac needs the native driver profile\n");
      return 2;
    }
    hal::protocol::secoc::Key key{};
    unsigned key_mode = 0;
    const hal::protocol::secoc::KeyFileError ke =
        hc.robot.key_file[0] != '/' ? hal::protocol::secoc::KeyFileError::kCannotOpen
                                    : hal::protocol::secoc::read_key_file(hc.robot.key_file, key, key_mode);
    if (ke != hal::protocol::secoc::KeyFileError::kOk) {
      std::fprintf(stderr, "wmr-emulator: [security] key_file '%s': %s (an absolute path, mode 0600)\n",
                   hc.robot.key_file, hal::protocol::secoc::to_string(ke));
      return 2;
    }
    eo.auth.set_key(key);
  }
  // cia402: the node ids are [bus] right_node_id / left_node_id (5, 6 unless set), the gear [drivers].
  if (eo.driver_profile == drivers::ProfileKind::kCia402) {
    eo.cia402.drive[0].node_id = static_cast<std::uint8_t>(hc.robot.right_node_id);
    eo.cia402.drive[1].node_id = static_cast<std::uint8_t>(hc.robot.left_node_id);
  }
  eo.cia402.drive[0].gear_ratio = hc.robot.cia402_gear_ratio;
  eo.cia402.drive[1].gear_ratio = hc.robot.cia402_gear_ratio;
  if (args.dump_od) {
    // The dictionary the EDS (hal/protocol/cia402_drive.eds) must list (tests/cia402/eds_check.py).
    const sim::drivers::Cia402Drive d(eo.cia402.drive[0]);
    std::fputs(d.od().dump().c_str(), stdout);
    return 0;
  }
  // The drivers' position counters at the configuration's resolution ([localisation], configs/README.md).
  {
    const localisation::CounterScaling scaling = config::counter_scaling(hc.robot);
    eo.native_counts_per_wheel_rev = localisation::counts_per_wheel_rev(drivers::ProfileKind::kNative, scaling);
    eo.vesc_counts_per_wheel_rev = localisation::counts_per_wheel_rev(drivers::ProfileKind::kVesc, scaling);
    eo.cia402.drive[0].increments_per_motor_rev = static_cast<std::int32_t>(hc.robot.cia402_increments_per_rev);
    eo.cia402.drive[1].increments_per_motor_rev = static_cast<std::int32_t>(hc.robot.cia402_increments_per_rev);
  }
  control::ControllerConfig controller_config;
  {
    const config::ConfigResult r = config::controller_config(hc.robot, controller_config);
    if (!r.ok()) return sim::config_error("wmr-emulator", r.message);
  }
  if (print_config) return hc.print(stdout) && std::fflush(stdout) == 0 ? 0 : 1;
  if (check_config) {
    std::printf("wmr-emulator: configuration ok (%s), fingerprint 0x%08x\n",
                config_file.empty() ? scenario_name.c_str() : config_file.c_str(), config::fingerprint(hc.robot));
    return 0;
  }
  if (bus_spec.empty()) bus_spec = hc.robot.bus_interface;
  if (bus_spec.empty()) {
    std::fprintf(stderr, "wmr-emulator: --bus SPEC is required (see --help)\n");
    return 2;
  }
  if (mode == "lockstep") {
    eo.mode = sim::node::EmulatorMode::kLockstep;
  } else if (mode == "realtime") {
    eo.mode = sim::node::EmulatorMode::kRealtime;
  } else {
    std::fprintf(stderr, "wmr-emulator: unknown mode %s\n", mode.c_str());
    return 2;
  }
  eo.period_s = hc.robot.period_s();  // one period of plant integration per Sync: dt = 1 / rate_hz
  eo.realtime_phase_s = 0.5 * eo.period_s;
  eo.check_config_fingerprint = true;
  eo.config_fingerprint = config::fingerprint(hc.robot);
  const sim::SimConfig& cfg = hc.plant;
  const double run_s = hc.robot.duration_s;
  if (run_s > kMaxTfS) {
    std::fprintf(stderr, "wmr-emulator: [loop] duration_s = %g is more than %g s (rows are kept in memory; --tf)\n",
                 run_s, kMaxTfS);
    return 2;
  }
  eo.steps = static_cast<std::uint64_t>(std::llround(run_s / eo.period_s));
  eo.duration_s = run_s;

  {  // --log and --stats on one file (a path, a symbolic or hard link to it): refused before either is written
    const util::OutputPath outs[] = {{"--log", log_path.c_str()}, {"--stats", stats_path.c_str()}};
    char msg[1024];
    if (!util::distinct_outputs(outs, 2, msg, sizeof msg)) {
      std::fprintf(stderr, "wmr-emulator: %s\n", msg);
      return util::kExitUsage;
    }
  }
  static hal::BusStorage storage;
  hal::BusOptions bo;
  // VESC frames have 29-bit ids, which the native id filter does not pass: a vesc emulator receives all.
  if (eo.driver_profile == drivers::ProfileKind::kNative) bo.rx_ids = hal::protocol::kEmulatorRxIds;
  const hal::OpenStatus os = hal::open_bus(bus_spec, storage, bo);
  if (os != hal::OpenStatus::kOk) {
    std::fprintf(stderr, "wmr-emulator: cannot open bus %s: %s\n", bus_spec.c_str(), hal::to_string(os));
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  // --pose-out: one datagram per published measurement to 127.0.0.1:PORT (an external localisation's feed).
  int pose_fd = -1;
  if (pose_out_port > 0) {
    pose_fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (pose_fd < 0) {
      std::fprintf(stderr, "wmr-emulator: --pose-out: socket: %s\n", std::strerror(errno));
      return 1;
    }
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(static_cast<std::uint16_t>(pose_out_port));
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    eo.pose_out = [pose_fd, to](double t_s, double x0_m, double y0_m, double phi_rad) {
      char line[128];
      const int n = std::snprintf(line, sizeof line, "%.17g %.17g %.17g %.17g\n", t_s, x0_m, y0_m, phi_rad);
      if (n > 0)
        (void)::sendto(pose_fd, line, static_cast<std::size_t>(n), 0, reinterpret_cast<const sockaddr*>(&to),
                       sizeof to);
    };
  }
  sim::Plant plant(hc.plant_params(), cfg.options, hc.initial_pose);
  // The reference only serves the log's y_d / e columns (the controller's own reference is in the firmware).
  const control::Trajectory trajectory = controller_config.trajectory;
  sim::node::Emulator emu(plant, trajectory, eo);
  // The log is written while the plant runs (flushed every second of plant time, at every fault transition,
  // when the firmware falls silent and at exit): a killed emulator keeps it up to the last second, never a cut row.
  sim::node::PlantCsvStream log;
  if (!log_path.empty()) {
    if (!log.open(log_path)) {
      std::fprintf(stderr, "wmr-emulator: cannot write %s\n", log_path.c_str());
      return 1;
    }
    emu.set_row_sink([&log](const sim::node::EmulatorRow& row) { log.write(row); });
    emu.set_idle_hook([&log] { log.flush(); });  // a silent firmware: the rows so far go to disk at once
  }
  hal::SteadyClock clock;
  const std::int64_t t0 = clock.now_ns();
  const int rc = emu.run(*storage.bus(), clock, &g_stop);
  const double wall = static_cast<double>(clock.now_ns() - t0) * 1e-9;
  if (!log_path.empty() && !log.close()) {
    std::fprintf(stderr, "wmr-emulator: cannot write %s\n", log_path.c_str());
    return 1;
  }
  const auto& c = emu.counters();
  if (!quiet) {
    std::printf(
        "wmr-emulator: %s %s, %zu periods in %.3f s; syncs %llu (dup %llu, unexpected %llu), commands %llu "
        "(stale %llu), command timeouts %llu, watchdog trips %llu, frames sent %llu, send failures %llu, "
        "decode rejects %llu\n",
        mode.c_str(), rc == 0 ? "done" : "FAILED", emu.rows().size(), wall, static_cast<unsigned long long>(c.syncs),
        static_cast<unsigned long long>(c.duplicate_syncs), static_cast<unsigned long long>(c.unexpected_syncs),
        static_cast<unsigned long long>(c.commands), static_cast<unsigned long long>(c.stale_commands),
        static_cast<unsigned long long>(c.command_timeouts), static_cast<unsigned long long>(c.watchdog_trips),
        static_cast<unsigned long long>(c.frames_sent), static_cast<unsigned long long>(c.send_failures),
        static_cast<unsigned long long>(c.decode.rejected()));
    std::printf(
        "wmr-emulator: E2E commands rejected %llu (bad CRC %llu, repeated R/L %llu/%llu, wrong sequence R/L "
        "%llu/%llu), undated %llu, bus rejects %llu, our ids in the extended id format ignored %llu\n",
        static_cast<unsigned long long>(c.commands_rejected), static_cast<unsigned long long>(c.decode.bad_crc),
        static_cast<unsigned long long>(c.e2e[0].repeated), static_cast<unsigned long long>(c.e2e[1].repeated),
        static_cast<unsigned long long>(c.e2e[0].wrong_sequence),
        static_cast<unsigned long long>(c.e2e[1].wrong_sequence), static_cast<unsigned long long>(c.undated_commands),
        static_cast<unsigned long long>(c.rx_rejected),
        static_cast<unsigned long long>(storage.bus()->counters().rx_wrong_id_format));
    if (c.config_fingerprint_mismatches > 0) {
      std::printf("wmr-emulator: %llu of %llu ConfigFingerprint frames differ from ours (0x%08x)\n",
                  static_cast<unsigned long long>(c.config_fingerprint_mismatches),
                  static_cast<unsigned long long>(c.config_fingerprints), eo.config_fingerprint);
    }
  }
  if (!stats_path.empty() &&
      !sim::node::write_emulator_stats(stats_path, c, rc == 0, storage.bus()->counters().rx_wrong_id_format)) {
    std::fprintf(stderr, "wmr-emulator: cannot write %s\n", stats_path.c_str());
    return 1;
  }
  // hal/util/exit_status.hpp: 0 done, 1 an idle timeout (no Sync) or a bus error.
  return rc == 0 ? util::kExitOk : util::kExitRuntimeError;
}
