// See through_firmware.hpp.
#include "tools/replay/through_firmware.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "firmware/runtime/scenario_config.hpp"
#include "hal/protocol/wmr_protocol.hpp"
#include "tools/canlog/canlog.hpp"

namespace wmr::tools::replay {
namespace {

namespace proto = hal::protocol;
using hal::CanFrame;

constexpr std::uint32_t kIdCmdR = proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverRight);
constexpr std::uint32_t kIdCmdL = proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverLeft);
constexpr std::uint32_t kSyncCounterModulo = 256;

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

struct Settings {
  std::string scenario = "s1";
  std::string controller = "sofbc";
  double nu = 1.0;
  long pose_stale = 3;
  int telemetry = -1;  // -1: from the log (ControllerStatus/Errors present)
  long long first_cycle = -1;  // -1: from the first Sync counter
  bool realtime = false;       // the firmware drained the bus right after Sync(k) (real-time loop)
  std::vector<std::pair<std::string, double>> gains;
};

bool parse_settings(const std::vector<std::string>& args, Settings& s) {
  for (const std::string& a : args) {
    const std::size_t eq = a.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "wmr-replay: --through-firmware setting '%s' is not KEY=VALUE\n", a.c_str());
      return false;
    }
    const std::string key = a.substr(0, eq);
    const std::string val = a.substr(eq + 1);
    char* end = nullptr;
    const double x = std::strtod(val.c_str(), &end);
    const bool numeric = end != val.c_str() && *end == '\0';
    if (key == "scenario") s.scenario = val;
    else if (key == "controller") s.controller = val;
    else if (key == "nu" && numeric) s.nu = x;
    else if (key == "pose_stale" && numeric) s.pose_stale = static_cast<long>(x);
    else if (key == "telemetry" && numeric) s.telemetry = x != 0.0 ? 1 : 0;
    else if (key == "first_cycle" && numeric) s.first_cycle = static_cast<long long>(x);
    else if (key == "mode" && (val == "lockstep" || val == "realtime")) s.realtime = val == "realtime";
    else if ((key.rfind("sofbc.", 0) == 0 || key.rfind("ofbc.", 0) == 0) && numeric) s.gains.emplace_back(key, x);
    else {
      std::fprintf(stderr, "wmr-replay: unknown or malformed --through-firmware setting '%s'\n", a.c_str());
      return false;
    }
  }
  return true;
}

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

  canlog::LogReader reader;
  if (!reader.open(log_path, lenient)) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 2;
  }
  std::vector<canlog::LogRecord> recs;
  canlog::LogRecord rec;
  while (reader.next(rec)) recs.push_back(rec);
  if (reader.failed()) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 2;
  }

  runtime::CycleConfig cc;
  const control::ControllerKind kind =
      s.controller == "ofbc" ? control::ControllerKind::kOfbc : control::ControllerKind::kSofbc;
  if ((s.controller != "ofbc" && s.controller != "sofbc") ||
      !runtime::scenario_controller_config(s.scenario.c_str(), kind, s.nu, cc.controller)) {
    std::fprintf(stderr, "wmr-replay: unknown scenario '%s' or controller '%s'\n", s.scenario.c_str(),
                 s.controller.c_str());
    return 2;
  }
  for (const auto& [key, v] : s.gains) {
    if (!apply_gain(cc.controller, key, v)) {
      std::fprintf(stderr, "wmr-replay: unknown gain '%s'\n", key.c_str());
      return 2;
    }
  }
  cc.supervisor.pose_stale_cycles = static_cast<std::uint32_t>(s.pose_stale);
  const bool log_has_telemetry = std::any_of(recs.begin(), recs.end(), [](const canlog::LogRecord& r) {
    return is_std(r.frame) && (r.frame.id == proto::kIdControllerStatus || r.frame.id == proto::kIdControllerErrors);
  });
  cc.telemetry = s.telemetry < 0 ? log_has_telemetry : s.telemetry == 1;

  auto cycle = std::make_unique<runtime::FirmwareCycle>(cc);
  // Inputs of a cycle: the firmware-bound frames recorded after the previous cycle's outputs and, in
  // lockstep, before this cycle's outputs (the emulator answers Sync(k)); in real time only those before
  // Sync(k) (the loop drains the bus right after sending Sync(k); later frames go to cycle k+1).
  std::vector<CanFrame> inputs;
  std::vector<CanFrame> next_inputs;
  inputs.reserve(runtime::kRxBufferFrames);
  auto take_input = [&](const CanFrame& f, std::vector<CanFrame>& into) {
    if (inputs.size() + next_inputs.size() < 2 * runtime::kRxBufferFrames && into.size() < runtime::kRxBufferFrames) {
      into.push_back(f);
    } else {
      cycle->note_frames_dropped(1);
    }
  };
  bool synced_this_cycle = false;
  std::uint64_t late_frames_taken_cycles = 0;  // real time: cycles that had consumed frames recorded after Sync(k)
  std::array<CanFrame, runtime::kMaxFramesOut> produced{};
  std::size_t n_produced = 0;
  std::size_t next_expected = 0;  // index into produced of the next recorded output
  bool cycle_open = false;
  std::uint64_t k = 0;
  std::uint64_t cycles = 0;
  std::uint64_t compared = 0;
  bool have_sync = false;
  bool k_used = false;  // a cycle already ran with the current k
  std::uint64_t last_run_k = 0;
  std::size_t cycle_line = 0;

  auto divergence = [&](std::size_t line, const char* what, const CanFrame* expected, std::int64_t t_ns,
                        std::string_view iface, const CanFrame* actual) {
    std::printf("DIVERGENCE at cycle k=%llu (t = %.2f s, cycle started at log line %zu), frame %zu of the cycle: %s\n",
                static_cast<unsigned long long>(k), static_cast<double>(k) * cc.period_s, cycle_line, next_expected,
                what);
    if (expected != nullptr) {
      std::printf("  expected (log line %zu): %s   [%s %s]\n", line, line_of(*expected, t_ns, iface).c_str(),
                  output_name(expected->id), describe(*expected).c_str());
    } else {
      std::printf("  expected: nothing more in this cycle\n");
    }
    if (actual != nullptr) {
      std::printf("  actual (firmware)     : %s   [%s %s]\n", line_of(*actual, t_ns, iface).c_str(),
                  output_name(actual->id), describe(*actual).c_str());
    } else {
      std::printf("  actual (firmware)     : nothing more in this cycle\n");
    }
    std::printf("%llu cycles and %llu frames identical before it.\n", static_cast<unsigned long long>(cycles - 1),
                static_cast<unsigned long long>(compared));
    return 1;
  };

  for (std::size_t i = 0; i < recs.size(); ++i) {
    const canlog::LogRecord& r = recs[i];
    const CanFrame& f = r.frame;
    if (is_std(f) && f.id == proto::kIdSync && f.dlc >= 1) {
      // The firmware sends Sync(k & 0xFF) at the start of cycle k; skipped real-time cycles advance k.
      const std::uint32_t c = f.data[0];
      if (!have_sync) {
        k = s.first_cycle >= 0 ? static_cast<std::uint64_t>(s.first_cycle) : c;
        have_sync = true;
        k_used = false;
      } else if (k_used) {
        const std::uint64_t base = last_run_k + 1;
        k = base + ((c + kSyncCounterModulo - static_cast<std::uint32_t>(base % kSyncCounterModulo)) % kSyncCounterModulo);
        k_used = false;
      }  // else: a repeated Sync before the cycle ran (lockstep start-up retries)
      synced_this_cycle = true;
      continue;
    }
    if (is_firmware_input(f)) {
      take_input(f, (s.realtime && synced_this_cycle) ? next_inputs : inputs);
      continue;
    }
    if (!is_firmware_output(f)) continue;  // heartbeats, other nodes' traffic

    if (f.id == kIdCmdR) {
      // A new cycle's outputs begin: the previous cycle must have produced exactly what was recorded.
      if (cycle_open && next_expected < n_produced) {
        return divergence(r.line, "the log has fewer frames than the firmware produced", nullptr, r.time_ns, r.iface,
                          &produced[next_expected]);
      }
      if (have_sync) {
        if (k_used) k = last_run_k + 1;  // no Sync since the previous cycle
      } else {
        k = cycles == 0 ? (s.first_cycle >= 0 ? static_cast<std::uint64_t>(s.first_cycle) : 0) : last_run_k + 1;
      }
      // The recorded ControllerStatus of this cycle carries the loop's timing statistics: hand them to
      // the cycle so its telemetry frame can be compared byte for byte.
      for (std::size_t j = i + 1; j < recs.size(); ++j) {
        const CanFrame& g = recs[j].frame;
        if (is_std(g) && g.id == kIdCmdR) break;
        if (is_std(g) && g.id == proto::kIdControllerStatus) {
          proto::ControllerStatus st{};
          proto::DecodeCounters dc{};
          if (proto::decode(g, st, dc) == proto::CodecStatus::kOk) {
            runtime::LoopTelemetry tel;
            tel.missed_cycles = st.missed_cycles;
            tel.exec_time_max_ns = std::llround(st.exec_time_max_s * 1e9);
            tel.period_jitter_max_ns = std::llround(st.period_jitter_max_s * 1e9);
            cycle->set_loop_telemetry(tel);
          }
          break;
        }
      }
      if (s.realtime && !next_inputs.empty()) {
        // Real time: the frames recorded between Sync(k) and the outputs may or may not have been in
        // the firmware's drain (the log cannot tell). Take the shortest prefix of them whose outputs
        // match the recorded ones; if none does, the firmware diverged (reported with none taken).
        std::vector<CanFrame> recorded;
        for (std::size_t j = i; j < recs.size(); ++j) {
          const CanFrame& g = recs[j].frame;
          if (j > i && is_std(g) && g.id == kIdCmdR) break;
          if (is_firmware_output(g)) recorded.push_back(g);
        }
        std::size_t take = 0;
        bool matched = false;
        for (std::size_t p = 0; p <= next_inputs.size() && !matched; ++p) {
          runtime::FirmwareCycle trial = *cycle;
          std::vector<CanFrame> in = inputs;
          in.insert(in.end(), next_inputs.begin(), next_inputs.begin() + static_cast<std::ptrdiff_t>(p));
          std::array<CanFrame, runtime::kMaxFramesOut> out{};
          const std::size_t n = trial.process(k, std::span<const CanFrame>(in.data(), in.size()), out);
          matched = n == recorded.size() &&
                    std::equal(recorded.begin(), recorded.end(), out.begin(),
                               [](const CanFrame& a, const CanFrame& b) { return same_content(a, b); });
          if (matched) take = p;
        }
        if (take > 0) ++late_frames_taken_cycles;
        inputs.insert(inputs.end(), next_inputs.begin(), next_inputs.begin() + static_cast<std::ptrdiff_t>(take));
        next_inputs.erase(next_inputs.begin(), next_inputs.begin() + static_cast<std::ptrdiff_t>(take));
      }
      n_produced = cycle->process(k, std::span<const CanFrame>(inputs.data(), inputs.size()), produced);
      inputs.swap(next_inputs);
      next_inputs.clear();
      synced_this_cycle = false;
      last_run_k = k;
      k_used = true;
      cycle_open = true;
      next_expected = 0;
      cycle_line = r.line;
      ++cycles;
    }
    if (!cycle_open) continue;  // outputs recorded before the first MotorCommandR: no cycle to pair them with
    if (next_expected >= n_produced) {
      return divergence(r.line, "the log has a frame the firmware did not produce", &f, r.time_ns, r.iface, nullptr);
    }
    if (!same_content(f, produced[next_expected])) {
      return divergence(r.line, "different frame", &f, r.time_ns, r.iface, &produced[next_expected]);
    }
    ++next_expected;
    ++compared;
  }
  if (cycle_open && next_expected < n_produced) {
    return divergence(recs.empty() ? 0 : recs.back().line, "the log ends before the cycle's last frame", nullptr, 0,
                      "-", &produced[next_expected]);
  }
  if (cycles == 0) {
    std::fprintf(stderr, "wmr-replay: %s has no firmware output (MotorCommand 0x201): nothing to compare\n",
                 log_path.c_str());
    return 2;
  }
  std::printf("identical: %llu cycles, %llu firmware frames compared (telemetry %s), %zu log frames",
              static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(compared),
              cc.telemetry ? "on" : "off", recs.size());
  if (s.realtime) {
    std::printf("; real time: %llu cycles had also drained frames recorded after their Sync",
                static_cast<unsigned long long>(late_frames_taken_cycles));
  }
  std::printf("\n");
  return 0;
}

}  // namespace wmr::tools::replay
