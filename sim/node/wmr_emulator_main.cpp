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

#include <cerrno>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <array>
#include <string>
#include <vector>

#include "hal/can/bus_factory.hpp"
#include "hal/can/spin_wait.hpp"
#include "hal/clock/clock.hpp"
#include "hal/util/exit_status.hpp"
#include "hal/util/same_file.hpp"
#include "firmware/config/localisation_config.hpp"
#include "hal/util/strict_number.hpp"
#include "sim/config.hpp"
#include "firmware/drivers/driver_options.hpp"
#include "sim/robot_config_host.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/scenario.hpp"
#include "hal/util/version.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

// Documented ranges (--help).
constexpr double kMinTfS = 0.02;
constexpr double kMaxTfS = 3600.0;        // rows are kept in memory for the end-of-run summary
constexpr double kMaxEventTimeS = kMaxTfS;  // --pose-stop ... --fault-clear
constexpr double kMinWatchdogMs = 1.0;
constexpr double kMaxWatchdogMs = 10'000.0;
constexpr double kMinIdleTimeoutS = 0.1;
constexpr double kMaxIdleTimeoutS = 86'400.0;
constexpr double kMaxPoseXY_m = 1e6;
constexpr double kMaxPosePhi_rad = 1e3;
constexpr long long kLockstepSpinMaxUs = wmr::hal::kMaxLockstepSpin_ns / 1000;  // 10 ms
constexpr long long kLockstepSpinDefaultUs = wmr::hal::kLockstepSpinDefault_us;

void usage() {
  std::fprintf(stdout,
               "usage: wmr-emulator --bus SPEC [--mode lockstep|realtime] [--scenario fig3|s1|s2] [--tf S]\n"
               "                    [--seed N] [--noise SIGMA] [--integrator rk4|euler] [--step S] [--config FILE]\n"
               "                    [--plant-config FILE] [--print-config] [--check-config]\n"
               "                    [--set key=value]... [--mismatch PCT] [--log FILE] [--initial-pose X,Y,PHI]\n"
               "                    [--pose-stop T] [--pose-resume T] [--estop-at T] [--reset-at T]\n"
               "                    [--fault-at T] [--fault-clear T] [--fault-bits N] [--fault-driver 1|2|3]\n"
               "                    [--watchdog-ms N] [--idle-timeout S] [--quiet]\n"
               "                    [--applied-offset V] [--applied-offset-at T] [--applied-offset-driver 1|2|3]\n"
               "                    [--stats FILE] [--lockstep-spin-us N]\n"
               "  SPEC: %s\n"
               "  --tf S in [%g, %g]; event times (--pose-stop ... --fault-clear) T in [0, %g] s;\n"
               "  --fault-bits N in [0, 255]; --watchdog-ms N in [%g, %g]; --idle-timeout S in [%g, %g];\n"
               "  --initial-pose X,Y in [-%g, %g] m, PHI in [-%g, %g] rad; plant options: see wmr-sim --help.\n"
               "  --lockstep-spin-us N in [0, %lld]: lockstep, poll for the firmware's frames up to N us before\n"
               "  blocking (0 = block at once; default %lld; real time never polls).\n"
               "  --log FILE is written while running (flushed every second of plant time and at every fault\n"
               "  transition: a kill never cuts a row). Exit 2: usage error.\n",
               wmr::hal::kBusSpecHelp, kMinTfS, kMaxTfS, kMaxEventTimeS, kMinWatchdogMs, kMaxWatchdogMs, kMinIdleTimeoutS, kMaxIdleTimeoutS,
               kMaxPoseXY_m, kMaxPoseXY_m, kMaxPosePhi_rad, kMaxPosePhi_rad, kLockstepSpinMaxUs, kLockstepSpinDefaultUs);
  std::fputs("  --no-localisation            no localisation node: no PoseXY/PoseHeading, no heartbeat 0x703 (a robot on\n"
             "                               wheel odometry, or poses from an external sender, docs/localisation.md)\n"
             "  --counter-inverted R|L|RL    that driver's position counter counts down going forwards (a mirrored\n"
             "                               motor; [localisation] *_polarity = inverted matches it)\n"
             "  --pose-out udp:PORT          each published measurement as a line 't x0 y0 phi' (s, m, m, rad: P_0 and\n"
             "                               heading) in a UDP datagram to 127.0.0.1:PORT (tools/localisation sender)\n"
             "  --driver-profile native|vesc|cia402  the motor drivers impersonated (default native)\n"
             "  --cia402-nodes R,L           CANopen node ids of the two CiA 402 drives, in [1, 127] (default 5,6)\n"
             "  --cia402-gear-ratio N        wheel torque / motor torque of the drives, in [1, 1000] (default 48)\n"
             "  --inject-drive-fault W@T:CODE  drive W (R|L) faults at T s with EMCY error code CODE (0x0001..0xFFFF)\n"
             "  --drive-fault-at-start W[:CODE]  drive W is in Fault from power-on (default code 0x5530)\n"
             "  --drive-never-boot W         drive W stays silent (no boot-up, heartbeat, SDO answer)\n"
             "  --drive-sdo-abort W@0xIIII:SS:0xCODE  drive W aborts the first SDO to object IIII sub SS with CODE\n"
             "  --drive-heartbeat-stop W@T   drive W's heartbeat producer goes silent at T s (PDOs go on)\n"
             "  --drive-quick-stop W@T       drive W's quick-stop input at T s (Operation enabled -> Quick stop)\n"
             "  --drive-late W@N[:B]         every N-th SYNC drive W answers B SYNCs late (its TPDOs carry the values of\n"
             "                               B SYNCs earlier; B in [1, 4], default 1)\n"
             "  --dump-od                    print the CiA 402 drive's object dictionary (right drive's node id), exit 0\n"
             "  --vesc-ids R,L               VESC ids, each in [0, 254], distinct (default 5,6)\n"
             "  --vesc-max-duty D            the VESCs' own duty limit, in [0.01, 1] (default 0.95)\n"
             "  --vesc-timeout-ms N          VESC command timeout (released after it), in [1, 60000] ms (default 500)\n"
             "  --vesc-status-rate-hz F      real time: VESC status rate, in [1, 1000] Hz (default 50; lockstep:\n"
             "                               every Sync)\n"
             "  --battery-V V                battery voltage V0, in [1, 100] V (default 24)\n"
             "  --battery-drain-V-per-s X    battery sag over time, in [0, 10] V/s (default 0)\n"
             "  --battery-R-ohm R            battery internal resistance (sag with load), in [0, 10] ohm (default 0)\n",
             stdout);
}
}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-emulator");
  using namespace wmr;
  using sim::Vec3;
  std::string bus_spec, mode, scenario_name = "s1", log_path, config_file, plant_config_file, stats_path;
  bool print_config = false, check_config = false;
  double tf = -1.0;
  bool quiet = false;
  Vec3 initial_pose = Vec3::Zero();
  bool have_initial_pose = false;
  sim::node::EmulatorOptions eo;
  eo.lockstep_spin_ns = kLockstepSpinDefaultUs * 1000;
  std::vector<sim::ConfigOverride> overrides;
  bool cli_profile = false;   // --driver-profile given (else [drivers] profile of the configuration)
  bool cli_vesc_ids = false;
  bool cli_cia402_nodes = false;  // --cia402-nodes given (else [bus] right_node_id / left_node_id)
  bool cli_cia402_gear = false;   // --cia402-gear-ratio given (else [drivers] cia402_gear_ratio)
  int pose_out_port = 0;          // --pose-out udp:PORT (0: none)
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-emulator: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto num = [&](double lo, double hi) -> double {
      const std::string v = val();
      double d = 0.0;
      if (!util::take_double("wmr-emulator", a.c_str(), v.c_str(), lo, hi, d)) std::exit(2);
      return d;
    };
    auto event_time = [&]() { return num(0.0, kMaxEventTimeS); };
    // cia402 option values: W = R|L; W@T; W@T:0xCODE; W@0xIIII:SS:0xCODE (strict: whole tokens, ranges).
    auto wheel_of = [&](const std::string& w) {
      int wheel = 0;
      if (!sim::drivers::parse_wheel(w, wheel)) {
        std::fprintf(stderr, "wmr-emulator: %s: '%s' is not a drive (R or L)\n", a.c_str(), w.c_str());
        std::exit(2);
      }
      return wheel;
    };
    auto hex = [&](const std::string& h, unsigned long long lo, unsigned long long hi) {
      unsigned long long v = 0;
      bool ok = h.size() > 2 && h.size() <= 10 && h[0] == '0' && (h[1] == 'x' || h[1] == 'X');
      for (std::size_t j = 2; ok && j < h.size(); ++j) {
        const char ch = h[j];
        const int d = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : ch >= 'A' && ch <= 'F' ? ch - 'A' + 10 : -1;
        ok = d >= 0;
        v = v * 16U + static_cast<unsigned>(d < 0 ? 0 : d);
      }
      if (!ok || v < lo || v > hi) {
        std::fprintf(stderr, "wmr-emulator: %s: '%s' is not a hex number 0x... in [0x%llX, 0x%llX]\n", a.c_str(), h.c_str(), lo, hi);
        std::exit(2);
      }
      return v;
    };
    auto at_time = [&](const std::string& v, std::string& rest) {
      // "W@T" or "W@T:REST": returns the wheel, T into the drive's option by the caller.
      const auto at = v.find('@');
      if (at == std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: %s: '%s' is not W@T (W = R|L)\n", a.c_str(), v.c_str());
        std::exit(2);
      }
      rest = v.substr(at + 1);
      return wheel_of(v.substr(0, at));
    };
    auto seconds = [&](const std::string& t) {
      double d = 0.0;
      if (!util::take_double("wmr-emulator", a.c_str(), t.c_str(), 0.0, kMaxEventTimeS, d)) std::exit(2);
      return d;
    };
    if (a == "--driver-profile") {
      cli_profile = true;
      const std::string v = val();
      if (!drivers::parse_profile_kind(v.c_str(), eo.driver_profile)) {
        std::fprintf(stderr, "wmr-emulator: --driver-profile: '%s' is not an emulated driver profile (native, vesc, cia402)\n",
                     v.c_str());
        return 2;
      }
    } else if (a == "--cia402-nodes") {
      std::array<std::uint8_t, 2> ids{};
      if (!drivers::parse_cia402_nodes("wmr-emulator", "--cia402-nodes", val().c_str(), ids)) return 2;
      eo.cia402.drive[0].node_id = ids[0];
      eo.cia402.drive[1].node_id = ids[1];
      cli_cia402_nodes = true;
    } else if (a == "--cia402-gear-ratio") {
      const double g = num(1.0, 1000.0);
      eo.cia402.drive[0].gear_ratio = g;
      eo.cia402.drive[1].gear_ratio = g;
      cli_cia402_gear = true;
    } else if (a == "--inject-drive-fault") {
      std::string rest;
      const int w = at_time(val(), rest);
      const auto colon = rest.find(':');
      if (colon == std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: %s: '%s' is not W@T:CODE\n", a.c_str(), rest.c_str());
        return 2;
      }
      eo.cia402.drive[w].fault_at_s = seconds(rest.substr(0, colon));
      eo.cia402.drive[w].fault_code = static_cast<std::uint16_t>(hex(rest.substr(colon + 1), 1, 0xFFFF));
    } else if (a == "--drive-fault-at-start") {
      const std::string v = val();
      const auto colon = v.find(':');
      const int w = wheel_of(v.substr(0, colon));
      eo.cia402.drive[w].fault_at_start = true;
      if (colon != std::string::npos) {
        eo.cia402.drive[w].start_fault_code = static_cast<std::uint16_t>(hex(v.substr(colon + 1), 1, 0xFFFF));
      }
    } else if (a == "--drive-never-boot") {
      eo.cia402.drive[wheel_of(val())].never_boot = true;
    } else if (a == "--drive-sdo-abort") {
      std::string rest;
      const int w = at_time(val(), rest);
      const auto c1 = rest.find(':');
      const auto c2 = c1 == std::string::npos ? std::string::npos : rest.find(':', c1 + 1);
      if (c2 == std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: %s: '%s' is not W@0xIIII:SS:0xCODE\n", a.c_str(), rest.c_str());
        return 2;
      }
      long long sub = 0;
      if (!util::take_int("wmr-emulator", "--drive-sdo-abort SS", rest.substr(c1 + 1, c2 - c1 - 1).c_str(), 0, 255, sub)) {
        return 2;
      }
      eo.cia402.drive[w].sdo_abort = sim::drivers::SdoAbortInjection{
          true, static_cast<std::uint16_t>(hex(rest.substr(0, c1), 0, 0xFFFF)), static_cast<std::uint8_t>(sub),
          static_cast<std::uint32_t>(hex(rest.substr(c2 + 1), 1, 0xFFFFFFFFULL))};
    } else if (a == "--drive-heartbeat-stop") {
      std::string rest;
      const int w = at_time(val(), rest);
      eo.cia402.drive[w].heartbeat_stop_s = seconds(rest);
    } else if (a == "--drive-quick-stop") {
      std::string rest;
      const int w = at_time(val(), rest);
      eo.cia402.drive[w].quick_stop_at_s = seconds(rest);
    } else if (a == "--drive-late") {
      // W@EVERY[:BY]: every EVERY-th SYNC drive W's TPDOs carry the values of BY SYNCs earlier (default 1).
      std::string rest;
      const int w = at_time(val(), rest);
      const auto colon = rest.find(':');
      long long every = 0;
      long long by = 1;
      if (!util::take_int("wmr-emulator", "--drive-late EVERY", rest.substr(0, colon).c_str(), 1, 1000000, every) ||
          (colon != std::string::npos &&
           !util::take_int("wmr-emulator", "--drive-late BY", rest.substr(colon + 1).c_str(), 1,
                           sim::drivers::kMaxLateSyncs, by))) {
        return 2;
      }
      eo.cia402.drive[w].late_every_syncs = static_cast<std::uint32_t>(every);
      eo.cia402.drive[w].late_by_syncs = static_cast<std::uint32_t>(by);
    } else if (a == "--dump-od") {
      // The dictionary the EDS (hal/protocol/cia402_drive.eds) must list (tests/cia402/eds_check.py).
      const sim::drivers::Cia402Drive d(eo.cia402.drive[0]);
      std::fputs(d.od().dump().c_str(), stdout);
      return 0;
    } else if (a == "--vesc-ids") {
      cli_vesc_ids = true;
      const std::string v = val();
      if (!drivers::parse_vesc_ids("wmr-emulator", "--vesc-ids", v.c_str(), eo.vesc.ids)) return 2;
    } else if (a == "--vesc-max-duty") eo.vesc.max_duty = num(0.01, 1.0);
    else if (a == "--vesc-timeout-ms") eo.vesc.timeout_s = num(1.0, 60000.0) * 1e-3;
    else if (a == "--vesc-status-rate-hz") eo.vesc.status_rate_hz = num(1.0, 1000.0);
    else if (a == "--battery-V") eo.vesc.battery_V = num(1.0, 100.0);
    else if (a == "--battery-drain-V-per-s") eo.vesc.drain_V_per_s = num(0.0, 10.0);
    else if (a == "--battery-R-ohm") eo.vesc.internal_resistance_ohm = num(0.0, 10.0);
    else if (a == "--bus") bus_spec = val();
    else if (a == "--mode") mode = val();
    else if (a == "--scenario") scenario_name = val();
    else if (a == "--tf") tf = num(kMinTfS, kMaxTfS);
    else if (a == "--seed") overrides.push_back({a, "seed", val()});
    else if (a == "--noise") overrides.push_back({a, "noise_sigma_m", val()});
    else if (a == "--integrator") overrides.push_back({a, "integrator", val()});
    else if (a == "--step") overrides.push_back({a, "step_s", val()});
    else if (a == "--mismatch") overrides.push_back({a, "mismatch_pct", val()});
    else if (a == "--config") config_file = val();
    else if (a == "--plant-config") plant_config_file = val();
    else if (a == "--print-config") print_config = true;
    else if (a == "--check-config") check_config = true;
    else if (a == "--set") {
      const std::string kv = val();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: --set needs key=value\n");
        return 2;
      }
      overrides.push_back({a, kv.substr(0, eq), kv.substr(eq + 1)});
    } else if (a == "--log") log_path = val();
    else if (a == "--initial-pose") {
      const std::string v = val();
      const auto c1 = v.find(',');
      const auto c2 = c1 == std::string::npos ? std::string::npos : v.find(',', c1 + 1);
      if (c2 == std::string::npos || v.find(',', c2 + 1) != std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: --initial-pose: '%s' is not X,Y,PHI\n", v.c_str());
        return 2;
      }
      const std::string xs = v.substr(0, c1), ys = v.substr(c1 + 1, c2 - c1 - 1), ps = v.substr(c2 + 1);
      double x = 0, y = 0, phi = 0;
      if (!util::take_double("wmr-emulator", "--initial-pose X", xs.c_str(), -kMaxPoseXY_m, kMaxPoseXY_m, x) ||
          !util::take_double("wmr-emulator", "--initial-pose Y", ys.c_str(), -kMaxPoseXY_m, kMaxPoseXY_m, y) ||
          !util::take_double("wmr-emulator", "--initial-pose PHI", ps.c_str(), -kMaxPosePhi_rad, kMaxPosePhi_rad,
                             phi)) {
        return 2;
      }
      initial_pose = Vec3{x, y, phi};
      have_initial_pose = true;
    }
    else if (a == "--pose-stop") eo.pose_stop_s = event_time();
    else if (a == "--pose-resume") eo.pose_resume_s = event_time();
    else if (a == "--estop-at") eo.estop_at_s = event_time();
    else if (a == "--reset-at") eo.reset_at_s = event_time();
    else if (a == "--fault-at") eo.fault_at_s = event_time();
    else if (a == "--fault-clear") eo.fault_clear_s = event_time();
    else if (a == "--fault-bits") {
      if (!util::take_uint("wmr-emulator", "--fault-bits", val().c_str(), 0, 255, eo.fault_bits)) return 2;
    } else if (a == "--fault-driver") {
      if (!util::take_int("wmr-emulator", "--fault-driver", val().c_str(), 1, 3, eo.fault_driver)) return 2;
    } else if (a == "--watchdog-ms") eo.watchdog_s = num(kMinWatchdogMs, kMaxWatchdogMs) * 1e-3;
    else if (a == "--idle-timeout") eo.idle_timeout_s = num(kMinIdleTimeoutS, kMaxIdleTimeoutS);
    else if (a == "--quiet") quiet = true;
    // Injection of a broken output stage (FaultReason 13 on the firmware side) and the counters as JSON.
    else if (a == "--applied-offset") {
      if (!util::take_double("wmr-emulator", "--applied-offset", val().c_str(), -48.0, 48.0, eo.applied_offset_V)) return 2;
    } else if (a == "--applied-offset-at") {
      if (!util::take_double("wmr-emulator", "--applied-offset-at", val().c_str(), 0.0, 1e6, eo.applied_offset_at_s)) return 2;
    } else if (a == "--applied-offset-driver") {
      if (!util::take_int("wmr-emulator", "--applied-offset-driver", val().c_str(), 1, 3, eo.applied_offset_driver)) return 2;
    } else if (a == "--no-localisation") {
      eo.localisation = false;
    } else if (a == "--counter-inverted") {
      const std::string v = val();
      if (v != "R" && v != "L" && v != "RL") {
        std::fprintf(stderr, "wmr-emulator: --counter-inverted: R, L or RL (got '%s')\n", v.c_str());
        return 2;
      }
      eo.counter_inverted = {v.find('R') != std::string::npos, v.find('L') != std::string::npos};
    } else if (a == "--pose-out") {
      const std::string v = val();
      long long port = 0;
      if (v.rfind("udp:", 0) != 0 || !util::take_int("wmr-emulator", "--pose-out", v.c_str() + 4, 1, 65535, port)) {
        std::fprintf(stderr, "wmr-emulator: --pose-out: udp:PORT with PORT in [1, 65535]\n");
        return 2;
      }
      pose_out_port = static_cast<int>(port);
    } else if (a == "--stats") stats_path = val();
    else if (a == "--lockstep-spin-us") {
      long long us = 0;
      if (!util::take_int("wmr-emulator", "--lockstep-spin-us", val().c_str(), 0, kLockstepSpinMaxUs, us)) return 2;
      eo.lockstep_spin_ns = us * 1000;
    }
    else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "wmr-emulator: unknown argument %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  // The configuration: scenario < --config < --plant-config < flags (sim/robot_config_host.hpp).
  sim::HostConfig hc;
  if (const int rc = sim::HostConfig::from_sources("wmr-emulator", scenario_name, config_file, plant_config_file, overrides, hc);
      rc != 0) {
    return rc;
  }
  if (have_initial_pose) {
    hc.initial_pose = initial_pose;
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
  // The drivers impersonated: [drivers] of the configuration unless --driver-profile / --vesc-ids say otherwise.
  if (!cli_profile) eo.driver_profile = static_cast<drivers::ProfileKind>(static_cast<std::uint8_t>(hc.robot.driver_profile));
  if (!cli_vesc_ids) {
    eo.vesc.ids = {static_cast<std::uint8_t>(hc.robot.vesc_right_id), static_cast<std::uint8_t>(hc.robot.vesc_left_id)};
  }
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
  // The configuration's node ids when it is a cia402 configuration (its defaults are 5/6 then); else 5, 6.
  if (eo.driver_profile == drivers::ProfileKind::kCia402 && !cli_cia402_nodes &&
      hc.robot.driver_profile == config::DriverProfileKind::kCia402) {
    eo.cia402.drive[0].node_id = static_cast<std::uint8_t>(hc.robot.right_node_id);
    eo.cia402.drive[1].node_id = static_cast<std::uint8_t>(hc.robot.left_node_id);
  }
  if (!cli_cia402_gear) {
    eo.cia402.drive[0].gear_ratio = hc.robot.cia402_gear_ratio;
    eo.cia402.drive[1].gear_ratio = hc.robot.cia402_gear_ratio;
  }
  // The flags that chose the drivers are part of the configuration this emulator runs: written back, so
  // that its fingerprint (and --print-config) is the firmware's for the same flags.
  if (cli_profile) {
    const config::ConfigResult r = config::set_from_flag(hc.robot, "drivers.profile", drivers::to_string(eo.driver_profile));
    if (!r.ok()) return sim::config_error("wmr-emulator", r.message);
  }
  if (cli_vesc_ids) {
    hc.robot.vesc_right_id = eo.vesc.ids[0];
    hc.robot.vesc_left_id = eo.vesc.ids[1];
    (void)config::mark_flag(hc.robot, "drivers.vesc_right_id");
    (void)config::mark_flag(hc.robot, "drivers.vesc_left_id");
  }
  if (cli_cia402_nodes) {
    hc.robot.right_node_id = eo.cia402.drive[0].node_id;
    hc.robot.left_node_id = eo.cia402.drive[1].node_id;
    (void)config::mark_flag(hc.robot, "bus.right_node_id");
    (void)config::mark_flag(hc.robot, "bus.left_node_id");
  }
  if (cli_cia402_gear) {
    hc.robot.cia402_gear_ratio = eo.cia402.drive[0].gear_ratio;
    (void)config::mark_flag(hc.robot, "drivers.cia402_gear_ratio");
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
      if (n > 0) (void)::sendto(pose_fd, line, static_cast<std::size_t>(n), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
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
    std::printf("wmr-emulator: E2E commands rejected %llu (bad CRC %llu, repeated R/L %llu/%llu, wrong sequence R/L "
                "%llu/%llu), undated %llu, bus rejects %llu, our ids in the extended id format ignored %llu\n",
                static_cast<unsigned long long>(c.commands_rejected), static_cast<unsigned long long>(c.decode.bad_crc),
                static_cast<unsigned long long>(c.e2e[0].repeated), static_cast<unsigned long long>(c.e2e[1].repeated),
                static_cast<unsigned long long>(c.e2e[0].wrong_sequence),
                static_cast<unsigned long long>(c.e2e[1].wrong_sequence),
                static_cast<unsigned long long>(c.undated_commands), static_cast<unsigned long long>(c.rx_rejected),
                static_cast<unsigned long long>(storage.bus()->counters().rx_wrong_id_format));
    if (c.config_fingerprint_mismatches > 0) {
      std::printf("wmr-emulator: %llu of %llu ConfigFingerprint frames differ from ours (0x%08x)\n",
                  static_cast<unsigned long long>(c.config_fingerprint_mismatches),
                  static_cast<unsigned long long>(c.config_fingerprints), eo.config_fingerprint);
    }
  }
  if (!stats_path.empty() && !sim::node::write_emulator_stats(stats_path, c, rc == 0, storage.bus()->counters().rx_wrong_id_format)) {
    std::fprintf(stderr, "wmr-emulator: cannot write %s\n", stats_path.c_str());
    return 1;
  }
  // hal/util/exit_status.hpp: 0 done, 1 an idle timeout (no Sync) or a bus error.
  return rc == 0 ? util::kExitOk : util::kExitRuntimeError;
}
