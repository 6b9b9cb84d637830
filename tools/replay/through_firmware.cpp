// See through_firmware.hpp.
#include "tools/replay/through_firmware.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "firmware/config/robot_config.hpp"
#include "hal/protocol/wmr_protocol.hpp"
#include "hal/util/strict_number.hpp"
#include "tools/canlog/canlog.hpp"

namespace wmr::tools::replay {
namespace {

namespace proto = hal::protocol;
using hal::CanFrame;

constexpr std::uint32_t kIdCmdR = proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverRight);
constexpr std::uint32_t kIdCmdL = proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverLeft);
constexpr std::uint32_t kSyncCounterModulo = 256;
constexpr std::size_t kStatusCounterByte = 7;       // MotorStatus.StatusCounter, bits 56..63 (wmr.dbc)
constexpr std::size_t kMaxChoicePoints = 16;        // real time: ambiguous cycles kept for backtracking
constexpr std::uint64_t kMaxTrials = 2'000'000;     // cycle evaluations before the search gives up

// One firmware cycle as recorded.
struct Cycle {
  std::uint64_t k = 0;
  std::size_t line = 0;                // log line of its MotorCommandR
  std::vector<hal::CanFrame> pre;      // firmware-bound frames before Sync(k) (lockstep: all of them)
  std::vector<hal::CanFrame> late;     // real time: after Sync(k), before the outputs
  std::vector<hal::CanFrame> outputs;  // what the firmware sent (MotorCommandR/L, telemetry)
  std::vector<std::size_t> output_lines;
  std::vector<std::int64_t> output_times;
  std::string iface;                   // interface name of the recorded outputs
  bool has_telemetry = false;
  runtime::LoopTelemetry telemetry{};
};

bool is_std(const CanFrame& f) { return !f.extended && !f.error && !f.rtr; }

bool is_firmware_output(const CanFrame& f) {
  return is_std(f) && (f.id == kIdCmdR || f.id == kIdCmdL || f.id == proto::kIdControllerStatus ||
                       f.id == proto::kIdControllerErrors);
}

bool is_firmware_input(const CanFrame& f) {
  if (!is_std(f)) return false;
  return std::find(proto::kFirmwareRxIds.begin(), proto::kFirmwareRxIds.end(), f.id) != proto::kFirmwareRxIds.end();
}

const char* output_name(std::uint32_t id) {
  switch (id) {
    case kIdCmdR: return "MotorCommandR";
    case kIdCmdL: return "MotorCommandL";
    case proto::kIdControllerStatus: return "ControllerStatus";
    case proto::kIdControllerErrors: return "ControllerErrors";
    default: return "frame";
  }
}

std::string line_of(const CanFrame& f, std::int64_t t_ns, std::string_view iface) {
  char buf[canlog::kMaxLineChars];
  const std::size_t n = canlog::format_candump_line(buf, t_ns, iface, f);
  return std::string(buf, n - 1);
}

// A readable decoding of a firmware output frame for the divergence report.
std::string describe(const CanFrame& f) {
  proto::DecodeCounters dc{};
  char buf[160];
  if (f.id == kIdCmdR || f.id == kIdCmdL) {
    proto::MotorCommand m{};
    if (proto::decode(f, m, dc) == proto::CodecStatus::kOk) {
      std::snprintf(buf, sizeof buf, "u = %+.3f V, mode %u, counter %u", m.voltage_V, static_cast<unsigned>(m.mode),
                    static_cast<unsigned>(m.counter));
      return buf;
    }
  } else if (f.id == proto::kIdControllerErrors) {
    proto::ControllerErrors m{};
    if (proto::decode(f, m, dc) == proto::CodecStatus::kOk) {
      std::snprintf(buf, sizeof buf, "e_x = %+.3f m, e_y = %+.3f m, e_phi = %+.4f rad, saturation %u", m.error_x_m,
                    m.error_y_m, m.error_phi_rad, static_cast<unsigned>(m.saturation_flags));
      return buf;
    }
  } else if (f.id == proto::kIdControllerStatus) {
    proto::ControllerStatus m{};
    if (proto::decode(f, m, dc) == proto::CodecStatus::kOk) {
      std::snprintf(buf, sizeof buf, "supervisor state %u, fault reason %u, counter %u",
                    static_cast<unsigned>(m.state), static_cast<unsigned>(m.reason), static_cast<unsigned>(m.counter));
      return buf;
    }
  }
  return "(not decodable)";
}

bool apply_gain(control::ControllerConfig& c, const std::string& key, double v);

struct Settings {
  std::string scenario = "s1";
  std::string controller;  // empty: the configuration's
  double nu = 1.0;
  bool have_nu = false;
  long pose_stale = 3;
  bool have_pose_stale = false;
  std::string config;      // --config FILE (firmware/config; [plant] ignored as by wmr-firmware)
  bool print_config = false;
  bool check_config = false;
  std::vector<std::pair<std::string, std::string>> keys;  // --set KEY=VALUE of the robot configuration
  int telemetry = -1;  // -1: from the log (ControllerStatus/Errors present)
  long long first_cycle = -1;  // -1: from the first Sync counter
  bool realtime = false;       // the firmware drained the bus right after Sync(k) (real-time loop)
  std::vector<std::pair<std::string, double>> gains;
};

bool parse_settings(const std::vector<std::string>& args, Settings& s) {
  constexpr const char* kProg = "wmr-replay";
  for (const std::string& a : args) {
    const std::size_t eq = a.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "wmr-replay: --set: '%s' is not GAIN=VALUE\n", a.c_str());
      return false;
    }
    const std::string key = a.substr(0, eq);
    const std::string val = a.substr(eq + 1);
    if (key == "scenario") {
      s.scenario = val;
    } else if (key == "controller") {
      s.controller = val;
    } else if (key == "nu") {
      if (!util::take_double(kProg, "--nu", val.c_str(), kMinNu, kMaxNu, s.nu)) return false;
      s.have_nu = true;
    } else if (key == "pose_stale") {
      if (!util::take_int(kProg, "--pose-stale", val.c_str(), 1, kMaxPoseStale, s.pose_stale)) return false;
      s.have_pose_stale = true;
    } else if (key == "config") {
      s.config = val;
    } else if (key == "print_config") {
      s.print_config = true;
    } else if (key == "check_config") {
      s.check_config = true;
    } else if (key == "telemetry") {
      s.telemetry = val == "0" ? 0 : 1;
    } else if (key == "first_cycle") {
      if (!util::take_int(kProg, "--first-cycle", val.c_str(), 0, kMaxFirstCycle, s.first_cycle)) return false;
    } else if (key == "mode") {
      if (val != "lockstep" && val != "realtime") {
        std::fprintf(stderr, "wmr-replay: --mode: '%s' is not lockstep or realtime\n", val.c_str());
        return false;
      }
      s.realtime = val == "realtime";
    } else if (key.rfind("sofbc.", 0) == 0 || key.rfind("ofbc.", 0) == 0) {
      control::ControllerConfig probe{};
      if (!apply_gain(probe, key, 0.0)) {
        std::fprintf(stderr, "wmr-replay: --set: unknown gain '%s'\n", key.c_str());
        return false;
      }
      double x = 0.0;
      const std::string opt = "--set " + key;
      if (!util::take_double(kProg, opt.c_str(), val.c_str(), kMinGain, kMaxGain, x)) return false;
      s.gains.emplace_back(key, x);
    } else if (config::find_key(key.c_str()) >= 0) {
      config::RobotConfig probe;
      const config::ConfigResult r = config::set_from_flag(probe, key.c_str(), val.c_str());
      if (!r.ok()) {
        std::fprintf(stderr, "wmr-replay: --set %s: %s\n", key.c_str(), r.message);
        return false;
      }
      s.keys.emplace_back(key, val);
    } else {
      std::fprintf(stderr, "wmr-replay: --set: unknown --through-firmware setting '%s'\n", a.c_str());
      return false;
    }
  }
  return true;
}

}  // namespace

bool check_settings(const std::vector<std::string>& settings) {
  Settings s;
  return parse_settings(settings, s);
}

namespace {

bool apply_gain(control::ControllerConfig& c, const std::string& key, double v) {
  auto& sg = c.sofbc;
  auto& og = c.ofbc;
  if (key == "sofbc.k1") sg.k1 = control::Vec2::Constant(v);
  else if (key == "sofbc.k2") sg.k2 = control::Vec2::Constant(v);
  else if (key == "sofbc.lambda") sg.lambda = v;
  else if (key == "sofbc.kd") sg.kd = v;
  else if (key == "sofbc.eps_t") sg.eps_t = v;
  else if (key == "sofbc.nu") sg.nu = v;
  else if (key == "sofbc.command_limit_V") sg.command_limit_V = v;
  else if (key == "ofbc.k1") og.k1 = control::Vec2::Constant(v);
  else if (key == "ofbc.k2") og.k2 = control::Vec2::Constant(v);
  else if (key == "ofbc.lambda") og.lambda = v;
  else if (key == "ofbc.kd") og.kd = v;
  else if (key == "ofbc.eps_t") og.eps_t = v;
  else return false;
  return true;
}

}  // namespace

int run_through_firmware(const std::string& log_path, const std::vector<std::string>& settings, bool lenient) {
  Settings s;
  if (!parse_settings(settings, s)) return 2;
  // The firmware's configuration, as wmr-firmware forms it: scenario < --config < flags.
  config::PaperScenario paper{};
  if (!config::parse_scenario(s.scenario.c_str(), paper)) {
    std::fprintf(stderr, "wmr-replay: unknown scenario '%s'\n", s.scenario.c_str());
    return 2;
  }
  static config::RobotConfig rc;
  rc = config::RobotConfig::paper(paper);
  if (!s.config.empty()) {
    const config::ConfigResult r = config::load_robot_config(s.config.c_str(), rc);
    if (!r.ok()) {
      std::fprintf(stderr, "wmr-replay: --config: %s\n", r.message);
      return 2;
    }
  }
  if (!s.controller.empty() && !config::set_from_flag(rc, "controller.kind", s.controller.c_str()).ok()) {
    std::fprintf(stderr, "wmr-replay: unknown controller '%s'\n", s.controller.c_str());
    return 2;
  }
  if (s.have_nu) {
    rc.sofbc.nu = s.nu;
    config::mark_flag(rc, "sofbc_nu");
  }
  if (s.have_pose_stale) {
    rc.supervisor.pose_stale_cycles = static_cast<std::uint32_t>(s.pose_stale);
    config::mark_flag(rc, "pose_stale_cycles");
  }
  for (const auto& [key, val] : s.keys) {
    const config::ConfigResult r = config::set_from_flag(rc, key.c_str(), val.c_str());
    if (!r.ok()) {
      std::fprintf(stderr, "wmr-replay: --set %s: %s\n", key.c_str(), r.message);
      return 2;
    }
  }
  runtime::CycleConfig cc;
  {
    const config::ConfigResult r = config::controller_config(rc, cc.controller);
    if (!r.ok()) {
      std::fprintf(stderr, "wmr-replay: --config: %s\n", r.message);
      return 2;
    }
  }
  for (const auto& [key, v] : s.gains) {
    if (!apply_gain(cc.controller, key, v)) {
      std::fprintf(stderr, "wmr-replay: unknown gain '%s'\n", key.c_str());
      return 2;
    }
  }
  cc.supervisor = rc.supervisor;
  cc.period_s = rc.period_s();  // t_k = k dt with dt = 1 / rate_hz, as in wmr-firmware
  const std::uint32_t ours = config::fingerprint(rc);
  if (s.print_config) return config::print_config(rc, stdout) && std::fflush(stdout) == 0 ? 0 : 1;
  if (s.check_config) {
    std::printf("wmr-replay: configuration ok (%s), fingerprint 0x%08x\n", s.config.empty() ? s.scenario.c_str() : s.config.c_str(), ours);
    return 0;
  }

  canlog::LogReader reader;
  if (!reader.open(log_path, lenient)) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 2;
  }
  std::vector<canlog::LogRecord> recs;
  canlog::LogRecord rec;
  std::deque<std::string> ifaces;  // stable storage of the interface names (reader views are short-lived)
  while (reader.next(rec)) {
    auto it = std::find(ifaces.begin(), ifaces.end(), rec.iface);
    if (it == ifaces.end()) it = ifaces.insert(ifaces.end(), std::string(rec.iface));
    rec.iface = *it;
    recs.push_back(rec);
  }
  if (reader.failed()) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 2;
  }

  // The recorded firmware's configuration (ConfigFingerprint telemetry, 0x382) against ours.
  std::uint64_t fingerprints = 0, fingerprint_mismatches = 0;
  std::uint32_t theirs = 0;
  for (const canlog::LogRecord& r : recs) {
    proto::ConfigFingerprint m;
    proto::DecodeCounters dc;
    if (!is_std(r.frame) || r.frame.id != proto::kIdConfigFingerprint || proto::decode(r.frame, m, dc) != proto::CodecStatus::kOk) {
      continue;
    }
    ++fingerprints;
    if (m.crc != ours) {
      if (fingerprint_mismatches == 0) theirs = m.crc;
      ++fingerprint_mismatches;
    }
  }
  if (fingerprint_mismatches > 0) {
    std::fprintf(stderr,
                 "wmr-replay: warning: the recorded firmware ran configuration 0x%08x, this replay 0x%08x (%llu of %llu "
                 "ConfigFingerprint frames differ): not the same robot configuration\n",
                 theirs, ours, static_cast<unsigned long long>(fingerprint_mismatches),
                 static_cast<unsigned long long>(fingerprints));
  }
  const bool log_has_telemetry = std::any_of(recs.begin(), recs.end(), [](const canlog::LogRecord& r) {
    return is_std(r.frame) && (r.frame.id == proto::kIdControllerStatus || r.frame.id == proto::kIdControllerErrors);
  });
  cc.telemetry = s.telemetry < 0 ? log_has_telemetry : s.telemetry == 1;
  cc.counters_track_k = !s.realtime;  // as wmr-firmware: lockstep counters are k mod 256

  // 1. Cut the log into cycles. A cycle starts with its MotorCommandR (the firmware's first output);
  //    k comes from the latest Sync (the loop sends Sync(k & 0xFF) at the start of cycle k; skipped
  //    real-time cycles advance k). Inputs: the firmware-bound frames since the previous cycle's outputs;
  //    in real time those recorded after Sync(k) are "late": the loop drained the bus right after
  //    sending Sync(k), so an unknown prefix of them was part of cycle k, the rest of cycle k+1.
  //    Lockstep: the loop stops receiving as soon as both MotorStatus frames of step k are in, so
  //    firmware-bound frames recorded after those two and before the cycle's MotorCommandR (e.g. a third
  //    node's EStop) were consumed by cycle k+1.
  std::vector<Cycle> cycles;
  {
    std::vector<CanFrame> pre;
    std::vector<CanFrame> late;
    std::vector<CanFrame> after_answer;  // lockstep: inputs after the step's MotorStatus pair
    unsigned status_seen = 0;            // lockstep: bit 0 right, bit 1 left MotorStatus of step k
    std::uint64_t k = 0;
    std::uint64_t last_k = 0;
    bool have_sync = false;
    bool k_used = false;
    bool synced = false;  // a Sync since the last outputs
    bool exit_pair = false;  // the previous frame was the loop's exit MotorCommandR
    for (std::size_t i = 0; i < recs.size(); ++i) {
      const canlog::LogRecord& r = recs[i];
      const CanFrame& f = r.frame;
      if (is_std(f) && f.id == proto::kIdSync && f.dlc >= 1) {
        const std::uint32_t c = f.data[0];
        if (!have_sync) {
          k = s.first_cycle >= 0 ? static_cast<std::uint64_t>(s.first_cycle) : c;
          have_sync = true;
          k_used = false;
        } else if (k_used) {
          const std::uint64_t base = last_k + 1;
          k = base + ((c + kSyncCounterModulo - static_cast<std::uint32_t>(base % kSyncCounterModulo)) %
                      kSyncCounterModulo);
          k_used = false;
        }  // else: a repeated Sync before the cycle ran (lockstep start-up retries)
        synced = true;
        continue;
      }
      if (is_firmware_input(f)) {
        // Real time: the firmware judges inputs by their age (receive timestamp vs. its drain time), so
        // the recorded time stands in for the receive timestamp (same host clock, CLOCK_REALTIME).
        CanFrame g = f;
        g.timestamp_ns = s.realtime ? r.time_ns : 0;
        if (s.realtime) {
          (synced ? late : pre).push_back(g);
        } else if (status_seen == 3U) {
          after_answer.push_back(g);
        } else {
          pre.push_back(g);
          if (have_sync && g.dlc == CanFrame::kMaxDlc && g.data[kStatusCounterByte] == (k % kSyncCounterModulo)) {
            if (g.id == proto::kIdMotorStatusBase + 1) status_seen |= 1U;
            if (g.id == proto::kIdMotorStatusBase + 2) status_seen |= 2U;
          }
        }
        continue;
      }
      if (!is_firmware_output(f)) continue;  // heartbeats, other nodes' traffic
      // The loop's exit frames (mode off, 0 V, to both drivers, on every way out of wmr-firmware) follow
      // the last cycle without a Sync of their own: not a cycle.
      if (have_sync && !synced && (f.id == kIdCmdR || (f.id == kIdCmdL && exit_pair))) {
        proto::MotorCommand m{};
        proto::DecodeCounters dc{};
        if (proto::decode(f, m, dc) == proto::CodecStatus::kOk && m.mode == proto::MotorMode::kOff &&
            m.voltage_V == 0.0 && (f.id == kIdCmdL || k_used)) {
          exit_pair = f.id == kIdCmdR;
          continue;
        }
      }
      if (f.id == kIdCmdR) {
        if (have_sync) {
          if (k_used) k = last_k + 1;  // no Sync since the previous cycle
        } else {
          k = cycles.empty() ? (s.first_cycle >= 0 ? static_cast<std::uint64_t>(s.first_cycle) : 0) : last_k + 1;
        }
        Cycle cy;
        cy.k = k;
        cy.line = r.line;
        cy.iface = std::string(r.iface);
        cy.pre.swap(pre);
        cy.late.swap(late);
        cycles.push_back(std::move(cy));
        pre.swap(after_answer);  // (pre is empty after the swap above)
        after_answer.clear();
        status_seen = 0;
        last_k = k;
        k_used = true;
        synced = false;
      }
      if (cycles.empty()) continue;  // outputs before the first MotorCommandR: no cycle to pair them with
      Cycle& cy = cycles.back();
      cy.outputs.push_back(f);
      cy.output_lines.push_back(r.line);
      cy.output_times.push_back(r.time_ns);
      if (f.id == proto::kIdControllerStatus && !cy.has_telemetry) {
        // The recorded loop statistics, handed back to the cycle so its telemetry compares exactly.
        proto::ControllerStatus st{};
        proto::DecodeCounters dc{};
        if (proto::decode(f, st, dc) == proto::CodecStatus::kOk) {
          cy.has_telemetry = true;
          cy.telemetry.missed_cycles = st.missed_cycles;
          cy.telemetry.exec_time_max_ns = std::llround(st.exec_time_max_s * 1e9);
          cy.telemetry.period_jitter_max_ns = std::llround(st.period_jitter_max_s * 1e9);
        }
      }
    }
  }
  if (cycles.empty()) {
    std::fprintf(stderr, "wmr-replay: %s has no firmware output (MotorCommand 0x201): nothing to compare\n",
                 log_path.c_str());
    return 2;
  }

  // 2. Run the cycles. Lockstep: every input of a cycle is consumed. Real time: the shortest prefix of
  //    the late frames that reproduces the recorded outputs, with backtracking over the last
  //    kMaxChoicePoints ambiguous cycles when a later cycle cannot be reproduced under any prefix.
  struct Trial {
    std::size_t matched = 0;  // leading frames equal to the recorded ones
    bool identical = false;
    std::array<CanFrame, runtime::kMaxFramesOut> out{};
    std::size_t n = 0;
  };
  auto run_cycle = [&](runtime::FirmwareCycle& fw, const Cycle& cy, const std::vector<CanFrame>& carry,
                       std::size_t take) {
    std::vector<CanFrame> in;
    in.reserve(carry.size() + cy.pre.size() + take);
    in.insert(in.end(), carry.begin(), carry.end());
    in.insert(in.end(), cy.pre.begin(), cy.pre.end());
    in.insert(in.end(), cy.late.begin(), cy.late.begin() + static_cast<std::ptrdiff_t>(take));
    if (in.size() > runtime::kRxBufferFrames) {
      fw.note_frames_dropped(in.size() - runtime::kRxBufferFrames);
      in.resize(runtime::kRxBufferFrames);
    }
    if (cy.has_telemetry) fw.set_loop_telemetry(cy.telemetry);
    Trial t;
    // Real time: the drain time is just before the cycle's first output (its recorded time); lockstep:
    // ages from the counters (rx_now 0), as wmr-firmware does.
    const std::int64_t rx_now = s.realtime && !cy.output_times.empty() ? cy.output_times.front() : 0;
    t.n = fw.process(cy.k, std::span<const CanFrame>(in.data(), in.size()), t.out, rx_now);
    while (t.matched < t.n && t.matched < cy.outputs.size() && same_content(t.out[t.matched], cy.outputs[t.matched])) {
      ++t.matched;
    }
    t.identical = t.matched == t.n && t.n == cy.outputs.size();
    return t;
  };

  struct ChoicePoint {
    std::size_t cycle = 0;
    runtime::FirmwareCycle state;
    std::vector<CanFrame> carry;
    std::size_t next_take = 0;
  };
  std::vector<ChoicePoint> choices;  // the newest kMaxChoicePoints ambiguous cycles
  runtime::FirmwareCycle fw(cc);
  std::vector<CanFrame> carry;       // late frames of the previous cycle that it did not consume
  std::size_t i = 0;
  std::size_t first_take = 0;
  std::size_t deepest = 0;
  bool have_deepest = false;
  Trial deepest_trial;
  std::size_t deepest_take = 0;
  std::uint64_t trials = 0;
  std::uint64_t late_taken = 0;
  std::uint64_t backtracks = 0;
  bool gave_up = false;
  while (i < cycles.size()) {
    const Cycle& cy = cycles[i];
    const std::size_t max_take = cy.late.size();
    const std::size_t min_take = s.realtime ? first_take : cy.late.size();
    bool found = false;
    Trial best;
    std::size_t best_take = min_take;
    for (std::size_t take = min_take; take <= max_take; ++take) {
      runtime::FirmwareCycle trial_fw = fw;
      Trial t = run_cycle(trial_fw, cy, carry, take);
      ++trials;
      if (t.identical) {
        if (s.realtime && take < max_take) {
          if (choices.size() == kMaxChoicePoints) choices.erase(choices.begin());
          choices.push_back({i, fw, carry, take + 1});
        }
        if (take > 0 && s.realtime) ++late_taken;
        fw = trial_fw;
        carry.assign(cy.late.begin() + static_cast<std::ptrdiff_t>(take), cy.late.end());
        found = true;
        break;
      }
      if (take == min_take || t.matched > best.matched) {
        best = t;
        best_take = take;
      }
    }
    if (found) {
      ++i;
      first_take = 0;
      continue;
    }
    if (!have_deepest || i > deepest) {
      have_deepest = true;
      deepest = i;
      deepest_trial = best;
      deepest_take = best_take;
    }
    if (choices.empty() || trials > kMaxTrials) {
      gave_up = trials > kMaxTrials;
      break;
    }
    ChoicePoint c = std::move(choices.back());
    choices.pop_back();
    ++backtracks;
    i = c.cycle;
    fw = c.state;
    carry = std::move(c.carry);
    first_take = c.next_take;
  }

  if (i < cycles.size()) {
    const Cycle& cy = cycles[deepest];
    const Trial& t = deepest_trial;
    const std::size_t j = t.matched;
    std::printf("DIVERGENCE at cycle k=%llu (t = %.2f s, cycle starts at log line %zu), frame %zu of the cycle: %s\n",
                static_cast<unsigned long long>(cy.k), static_cast<double>(cy.k) * cc.period_s, cy.line, j,
                j < t.n && j < cy.outputs.size() ? "different frame"
                : j < t.n                        ? "the log has fewer frames than the firmware produced"
                                                 : "the log has a frame the firmware did not produce");
    if (j < cy.outputs.size()) {
      std::printf("  expected (log line %zu): %s   [%s %s]\n", cy.output_lines[j],
                  line_of(cy.outputs[j], cy.output_times[j], cy.iface).c_str(), output_name(cy.outputs[j].id),
                  describe(cy.outputs[j]).c_str());
    } else {
      std::printf("  expected: nothing more in this cycle\n");
    }
    if (j < t.n) {
      const std::int64_t when = cy.output_times.empty() ? 0 : cy.output_times[std::min(j, cy.output_times.size() - 1)];
      std::printf("  actual (firmware)     : %s   [%s %s]\n", line_of(t.out[j], when, cy.iface).c_str(),
                  output_name(t.out[j].id), describe(t.out[j]).c_str());
    } else {
      std::printf("  actual (firmware)     : nothing more in this cycle\n");
    }
    std::printf("%zu cycles identical before it", deepest);
    if (s.realtime) {
      std::printf(" (real time: inputs %zu before Sync, %zu after it of which %zu tried first; %llu backtracks%s)",
                  cy.pre.size(), cy.late.size(), deepest_take, static_cast<unsigned long long>(backtracks),
                  gave_up ? ", search limit reached" : "");
    }
    std::printf(".\n");
    return 1;
  }
  std::size_t frames = 0;
  for (const Cycle& cy : cycles) frames += cy.outputs.size();
  std::printf("identical: %zu cycles, %zu firmware frames compared (telemetry %s), %zu log frames", cycles.size(),
              frames, cc.telemetry ? "on" : "off", recs.size());
  std::printf("; config fingerprint 0x%08x, %llu recorded ConfigFingerprint frames, %llu differ", ours,
              static_cast<unsigned long long>(fingerprints), static_cast<unsigned long long>(fingerprint_mismatches));
  if (s.realtime) {
    std::printf("; real time: %llu cycles had also drained frames recorded after their Sync, %llu backtracks",
                static_cast<unsigned long long>(late_taken), static_cast<unsigned long long>(backtracks));
  }
  std::printf("\n");
  return 0;
}

}  // namespace wmr::tools::replay
