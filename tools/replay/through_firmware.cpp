// See through_firmware.hpp.
#include "tools/replay/through_firmware.hpp"

#include "firmware/config/driver_config.hpp"
#include "firmware/config/options.hpp"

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

#include "firmware/config/robot_config.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "hal/protocol/canopen.hpp"
#include "hal/protocol/secoc.hpp"
#include "hal/protocol/wmr_protocol.hpp"
#include "hal/util/strict_number.hpp"
#include "tools/canlog/canlog.hpp"

namespace wmr::tools::replay {
namespace {

namespace proto = hal::protocol;
namespace co = hal::canopen;
using hal::CanFrame;

constexpr std::uint32_t kIdCmdR = proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverRight);
constexpr std::uint32_t kIdCmdL = proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverLeft);
constexpr std::uint32_t kSyncCounterModulo = 256;
constexpr std::size_t kMaxChoicePoints = 16;     // real time: ambiguous cycles kept for backtracking
constexpr std::uint64_t kMaxTrials = 2'000'000;  // cycle evaluations before the search gives up

// One firmware cycle as recorded.
struct Cycle {
  std::uint64_t k = 0;
  std::size_t line = 0;                // log line of its MotorCommandR
  std::vector<hal::CanFrame> pre;      // firmware-bound frames before Sync(k) (lockstep: all of them)
  std::vector<hal::CanFrame> late;     // real time: after Sync(k), before the outputs
  std::vector<hal::CanFrame> outputs;  // what the firmware sent (MotorCommandR/L, telemetry)
  std::vector<std::size_t> output_lines;
  std::vector<std::int64_t> output_times;
  std::string iface;  // interface name of the recorded outputs
  bool has_telemetry = false;
  runtime::LoopTelemetry telemetry{};
  std::size_t bound = 0;  // lockstep stream: the record index at which the loop stopped receiving
};

bool is_std(const CanFrame& f) { return !f.extended && !f.error && !f.rtr; }

// The recorded frames by the driver profile the firmware ran with: `d` is a DriverSet of the same
// DriverConfig the cycle runs with, and its classify() says which frames are the firmware's commands to its
// drives and which its drives' feedback (the profile's own ids; the predefined CANopen connection set
// overlaps the native ids, so a frame is judged by the configured profile, never by its id alone).
// The profile's command / reconfiguration frames to the configured drives (emit, shutdown).
bool is_driver_output(const drivers::DriverSet& d, const CanFrame& f) {
  const drivers::FrameClass c = d.classify(f);
  return c.ours && drivers::can_actuate(c.role);
}
const char* nmt_name(std::uint8_t cs) {
  switch (static_cast<co::NmtCommand>(cs)) {
    case co::NmtCommand::kStart:
      return "start";
    case co::NmtCommand::kStop:
      return "stop";
    case co::NmtCommand::kEnterPreOperational:
      return "enter pre-operational";
    case co::NmtCommand::kResetNode:
      return "reset node";
    case co::NmtCommand::kResetCommunication:
      return "reset communication";
  }
  return "unknown";
}
bool is_sync(const CanFrame& f) { return is_std(f) && f.id == proto::kIdSync && f.dlc >= 1; }

// native, vesc: the cycle's first driver output (the right wheel's command) and the second (the left's).
bool is_cmd(const drivers::DriverSet& d, const CanFrame& f, int wheel) {
  const drivers::FrameClass c = d.classify(f);
  return c.ours && c.role == drivers::FrameRole::kCommand && c.wheel == wheel;
}
bool is_cmd_r(const drivers::DriverSet& d, const CanFrame& f) { return is_cmd(d, f, 0); }
bool is_cmd_l(const drivers::DriverSet& d, const CanFrame& f) { return is_cmd(d, f, 1); }
// The loop's exit frame: native mode off 0 V; vesc SET_CURRENT 0.
bool is_exit_off(const drivers::DriverSet& d, const CanFrame& f) {
  if (d.vesc() != nullptr) {
    return (f.id >> 8U) == drivers::vesc::kCmdSetCurrent && f.dlc == 4 && drivers::vesc::get_be32(f.data.data()) == 0;
  }
  proto::MotorCommand m{};
  proto::DecodeCounters dc{};
  return proto::decode(f, m, dc) == proto::CodecStatus::kOk && m.mode == proto::MotorMode::kOff && m.voltage_V == 0.0;
}

bool is_telemetry(const CanFrame& f) {
  return is_std(f) && (f.id == proto::kIdControllerStatus || f.id == proto::kIdControllerErrors);
}

// FirmwareCycle::process()'s outputs: the profile's driver frames and the telemetry.
bool is_firmware_output(const drivers::DriverSet& d, const CanFrame& f) {
  // [security] auth = cmac: the native profile's CommandMac (not a drive command: classify leaves it out).
  if (d.kind() == drivers::ProfileKind::kNative && is_std(f) && f.id == proto::kIdCommandMac) return true;
  return is_driver_output(d, f) || is_telemetry(f);
}

// What else the firmware's loop sends (after process(): heartbeat, ConfigFingerprint; the SYNC of the next
// cycle): the first of these after a SYNC also ends the time in which that cycle could receive.
bool is_firmware_loop_frame(const CanFrame& f) {
  return is_sync(f) ||
         (is_std(f) && (f.id == proto::kIdHeartbeatBase + static_cast<std::uint32_t>(proto::NodeId::kFirmware) ||
                        f.id == proto::kIdConfigFingerprint));
}

// The firmware-bound frames: the configured drives' feedback that the profile decodes, and the native ids
// the firmware receives (poses, EStop, heartbeats, ...).
bool is_firmware_input(const drivers::DriverSet& d, const CanFrame& f) {
  if (f.rtr || f.error) return false;
  const drivers::FrameClass c = d.classify(f);
  if (c.ours && c.role == drivers::FrameRole::kFeedback) return true;
  if (!is_std(f)) return false;
  return std::find(proto::kFirmwareRxIds.begin(), proto::kFirmwareRxIds.end(), f.id) != proto::kFirmwareRxIds.end();
}

// The profile's name of its own frames and of the SYNC (cia402), else the telemetry's.
const char* output_name(const drivers::DriverSet& d, const CanFrame& f) {
  const drivers::FrameClass c = d.classify(f);
  if (c.ours || (c.role == drivers::FrameRole::kCommand && is_sync(f))) return c.name;
  switch (f.id) {
    case proto::kIdCommandMac:
      return "CommandMac";
    case proto::kIdControllerStatus:
      return "ControllerStatus";
    case proto::kIdControllerErrors:
      return "ControllerErrors";
    default:
      return "frame";
  }
}

std::string line_of(const CanFrame& f, std::int64_t t_ns, std::string_view iface) {
  char buf[canlog::kMaxLineChars];
  const std::size_t n = canlog::format_candump_line(buf, t_ns, iface, f);
  return std::string(buf, n - 1);
}

// A readable decoding of a firmware output frame for the divergence report.
std::string describe(const drivers::DriverSet& d, const CanFrame& f) {
  proto::DecodeCounters dc{};
  char buf[160];
  if (const drivers::Cia402Profile* cia402 = d.cia402()) {
    const drivers::FrameClass c = d.classify(f);
    const bool nmt = c.ours && f.id == co::kCobNmt;
    if (c.ours && c.role == drivers::FrameRole::kCommand && f.dlc == 4) {  // RPDO1
      std::snprintf(buf, sizeof buf, "controlword 0x%04X, target torque %d per mille, node %u",
                    static_cast<unsigned>(co::le16(f, 0)), static_cast<int>(static_cast<std::int16_t>(co::le16(f, 2))),
                    static_cast<unsigned>(cia402->params().node_id[static_cast<std::size_t>(c.wheel)]));
      return buf;
    }
    if (c.ours && c.role == drivers::FrameRole::kReconfigure && !nmt && f.dlc == 8) {  // SDO request
      std::snprintf(buf, sizeof buf, "SDO %s 0x%04X sub %u, data 0x%08X, node %u",
                    f.data[0] == co::kSdoUploadRequest ? "upload" : "download", static_cast<unsigned>(co::sdo_index(f)),
                    static_cast<unsigned>(co::sdo_subindex(f)), static_cast<unsigned>(co::le32(f, 4)),
                    static_cast<unsigned>(f.id - co::kCobSdoRxBase));
      return buf;
    }
    if (nmt) {
      std::snprintf(buf, sizeof buf, "command 0x%02X (%s) to node %u", static_cast<unsigned>(f.data[0]),
                    nmt_name(f.data[0]), static_cast<unsigned>(f.data[1]));
      return buf;
    }
    if (is_sync(f)) {
      std::snprintf(buf, sizeof buf, "SYNC counter %u", static_cast<unsigned>(f.data[0]));
      return buf;
    }
  }
  if (d.vesc() != nullptr && f.extended && f.dlc == 4) {
    const double scale =
        (f.id >> 8U) == drivers::vesc::kCmdSetDuty ? drivers::vesc::kDutyScale : drivers::vesc::kCurrentScale;
    std::snprintf(buf, sizeof buf, "%s %.5f, vesc id %u", (f.id >> 8U) == 0 ? "duty" : "current A",
                  static_cast<double>(drivers::vesc::get_be32(f.data.data())) / scale,
                  static_cast<unsigned>(f.id & 0xFFU));
    return buf;
  }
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
  } else if (f.id == proto::kIdCommandMac) {
    proto::CommandMac m{};
    if (proto::decode(f, m, dc) == proto::CodecStatus::kOk) {
      std::snprintf(buf, sizeof buf, "MAC 0x%08X, counter %u", static_cast<unsigned>(m.mac),
                    static_cast<unsigned>(m.counter));
      return buf;
    }
  } else if (f.id == proto::kIdControllerStatus) {
    proto::ControllerStatus m{};
    if (proto::decode(f, m, dc) == proto::CodecStatus::kOk) {
      std::snprintf(buf, sizeof buf, "supervisor state %u, fault reason %u, counter %u", static_cast<unsigned>(m.state),
                    static_cast<unsigned>(m.reason), static_cast<unsigned>(m.counter));
      return buf;
    }
  }
  return "(not decodable)";
}

// What one run of a cycle gave against the recorded outputs.
struct Trial {
  std::size_t matched = 0;  // leading frames equal to the recorded ones
  bool identical = false;
  std::array<CanFrame, runtime::kMaxFramesOut> out{};
  std::size_t n = 0;
};

// A log whose first cycle is not the firmware's cycle 0 (the recorder started after the firmware) cannot be
// reproduced: the state the firmware built in the cycles before (observer, adaptive bounds, the supervisor's
// counters and latches) is not in the log. Said as such when the first cycle already differs.
bool explain_unreproducible(const Cycle& first, std::size_t identical_before, double period_s) {
  if (identical_before != 0 || first.k == 0) return false;
  std::printf(
      "NOT REPRODUCIBLE: the recording starts at the firmware's cycle k=%llu (t = %.2f s, log line %zu), "
      "not at its cycle 0: the state the firmware built in cycles 0-%llu (observer, adaptive bounds, "
      "supervisor counters) is not in the log, so no replay can give the recorded frames bit for bit. "
      "Start the recorder before the firmware and replay the whole log.\n",
      static_cast<unsigned long long>(first.k), static_cast<double>(first.k) * period_s, first.line,
      static_cast<unsigned long long>(first.k - 1));
  return true;
}

// The first divergence of cycle cy: its frame, the recorded one and the firmware's, decoded.
void print_divergence(const drivers::DriverSet& d, const Cycle& cy, const Trial& t, double period_s) {
  const std::size_t j = t.matched;
  std::printf("DIVERGENCE at cycle k=%llu (t = %.2f s, cycle starts at log line %zu), frame %zu of the cycle: %s\n",
              static_cast<unsigned long long>(cy.k), static_cast<double>(cy.k) * period_s, cy.line, j,
              j < t.n && j < cy.outputs.size() ? "different frame"
              : j < t.n                        ? "the log has fewer frames than the firmware produced"
                                               : "the log has a frame the firmware did not produce");
  if (j < cy.outputs.size()) {
    std::printf("  expected (log line %zu): %s   [%s %s]\n", cy.output_lines[j],
                line_of(cy.outputs[j], cy.output_times[j], cy.iface).c_str(), output_name(d, cy.outputs[j]),
                describe(d, cy.outputs[j]).c_str());
  } else {
    std::printf("  expected: nothing more in this cycle\n");
  }
  if (j < t.n) {
    const std::int64_t when = cy.output_times.empty() ? 0 : cy.output_times[std::min(j, cy.output_times.size() - 1)];
    std::printf("  actual (firmware)     : %s   [%s %s]\n", line_of(t.out[j], when, cy.iface).c_str(),
                output_name(d, t.out[j]), describe(d, t.out[j]).c_str());
  } else {
    std::printf("  actual (firmware)     : nothing more in this cycle\n");
  }
  if (j < t.n && j < cy.outputs.size() && cy.outputs[j].id == proto::kIdCommandMac &&
      t.out[j].id == proto::kIdCommandMac && j >= 2) {  // the frames before j (the cycle's two commands) matched
    std::printf(
        "  the commands are identical, their CommandMac is not: [security] key_file is not the key the "
        "recording was made with\n");
  }
}

// The settings as run_through_firmware() takes them; realtime: the firmware drained the bus right after
// Sync(k) (real-time loop), from the --mode flag (loop.mode, given on the command line).
struct Settings {
  const FirmwareArgs& args;
  bool realtime = false;
};

// The robot keys of the command line over cfg, in order (the messages of wmr-firmware).
bool apply_keys(const FirmwareArgs& a, config::RobotConfig& cfg) {
  constexpr const char* kProg = "wmr-replay";
  for (const FirmwareArgs::Key& k : a.keys) {
    if (!cli::apply_one(kProg, cli::KeyArg{k.option.c_str(), k.key.c_str(), k.key.size(), k.value.c_str()}, cfg)) {
      return false;
    }
  }
  if (a.keys.empty()) return true;
  const config::ConfigResult r = config::check_keys(cfg);
  if (!r.ok()) std::fprintf(stderr, "%s: the flags: %s\n", kProg, r.message);
  return r.ok();
}

}  // namespace

bool check_settings(const FirmwareArgs& args) {
  static config::RobotConfig probe;
  probe = config::RobotConfig::paper(config::PaperScenario::kS1);
  return apply_keys(args, probe);
}

namespace {

// The loop's statistics as the recorded ControllerStatus carries them (handed back so telemetry compares).
void take_recorded_telemetry(Cycle& cy, const CanFrame& f) {
  if (cy.has_telemetry || !is_std(f) || f.id != proto::kIdControllerStatus) return;
  proto::ControllerStatus st{};
  proto::DecodeCounters dc{};
  if (proto::decode(f, st, dc) != proto::CodecStatus::kOk) return;
  cy.has_telemetry = true;
  cy.telemetry.missed_cycles = st.missed_cycles;
  cy.telemetry.exec_time_max_ns = std::llround(st.exec_time_max_s * 1e9);
  cy.telemetry.period_jitter_max_ns = std::llround(st.period_jitter_max_s * 1e9);
}

// The loop's shut-down at the end of the log: the record index of its first frame when the last frames the
// firmware sent (outputs and SYNCs) have the ids and lengths of the profile's shut-down frames, else
// recs.size().
std::size_t shutdown_start(const std::vector<canlog::LogRecord>& recs, const drivers::DriverSet& probe) {
  std::array<CanFrame, drivers::kMaxShutdownFrames> off{};
  const std::size_t n_off = probe.shutdown(0, off);
  std::vector<std::size_t> own;  // record indices of the firmware's outputs and SYNCs
  for (std::size_t i = 0; i < recs.size(); ++i) {
    if (is_sync(recs[i].frame) || is_firmware_output(probe, recs[i].frame)) own.push_back(i);
  }
  if (n_off == 0 || own.size() < n_off) return recs.size();
  for (std::size_t j = 0; j < n_off; ++j) {
    const CanFrame& f = recs[own[own.size() - n_off + j]].frame;
    if (is_std(f) != is_std(off[j]) || f.id != off[j].id || f.dlc != off[j].dlc) return recs.size();
  }
  return own[own.size() - n_off];
}

// The cycle k of a SYNC carrying counter c: the first one is --first-cycle when given, else the smallest k
// whose SYNC has that counter; a later one is the next k after `prev` with that counter (skipped cycles
// advance k). SYNC counters repeat after 256 (native) or 240 (cia402).
constexpr std::uint64_t kMaxSyncUnwrap = 256;
std::uint64_t first_sync_cycle(const drivers::DriverSet& probe, std::uint8_t c, long long first_cycle) {
  if (first_cycle >= 0) return static_cast<std::uint64_t>(first_cycle);
  std::uint64_t k = 0;
  while (k < kMaxSyncUnwrap && probe.sync_frame(k).data[0] != c) ++k;
  return k;
}
std::uint64_t next_sync_cycle(const drivers::DriverSet& probe, std::uint8_t c, std::uint64_t prev) {
  std::uint64_t k = prev + 1;
  while (k - prev <= kMaxSyncUnwrap && probe.sync_frame(k).data[0] != c) ++k;
  return k;
}

// Real time, cia402: cycles cut at the loop's SYNCs (it sends SYNC(k) at the start of cycle k, then drains,
// then process(): skipped cycles advance k, unwrapped from the CiA 301 counter), so cycles whose outputs
// are all start-up frames or none are cut right. Inputs recorded after cycle k-1's first output and before
// SYNC(k): "pre" of cycle k; after SYNC(k) and before cycle k's first output: "late" (an unknown prefix was
// drained by cycle k, see the search). Receive timestamps are the recorded times. The shut-down frames at
// the end are not a cycle.
// cia402's SYNC counter steps by one per SYNC (CiA 301), also over skipped cycles: the cycle index of the
// i-th recorded SYNC is k0 + i + the cycles the firmware reports missed since the first (its ControllerStatus
// telemetry, MissedCycles, sent in that very cycle); without telemetry, one cycle per SYNC.
void cia402_cycles_from_telemetry(std::vector<Cycle>& cycles) {
  if (cycles.empty()) return;
  const std::uint64_t k0 = cycles[0].k;
  const std::uint16_t m0 = cycles[0].has_telemetry ? static_cast<std::uint16_t>(cycles[0].telemetry.missed_cycles) : 0;
  std::uint64_t prev = k0;
  for (std::size_t i = 1; i < cycles.size(); ++i) {
    std::uint64_t k = prev + 1;
    if (cycles[i].has_telemetry) {
      const auto missed =
          static_cast<std::uint16_t>(static_cast<std::uint16_t>(cycles[i].telemetry.missed_cycles) - m0);
      k = std::max(k, k0 + i + missed);
    }
    cycles[i].k = k;
    prev = k;
  }
}

std::vector<Cycle> cut_realtime_at_syncs(const std::vector<canlog::LogRecord>& recs, const drivers::DriverSet& probe,
                                         long long first_cycle) {
  const std::size_t exit_from = shutdown_start(recs, probe);
  std::vector<Cycle> cycles;
  std::vector<CanFrame> pending;  // inputs not yet assigned (after the previous cycle's first output)
  bool have_sync = false;
  bool outputs_seen = false;  // the current cycle has had its first output
  for (std::size_t i = 0; i < exit_from; ++i) {
    const canlog::LogRecord& r = recs[i];
    const CanFrame& f = r.frame;
    if (is_sync(f)) {
      const std::uint8_t c = f.data[0];
      // cia402: one cycle per SYNC here, the skipped ones from the telemetry below.
      std::uint64_t k = 0;
      if (cycles.empty()) {
        k = first_sync_cycle(probe, c, first_cycle);
      } else if (probe.kind() == drivers::ProfileKind::kCia402) {
        k = cycles.back().k + 1;
      } else {
        k = next_sync_cycle(probe, c, cycles.back().k);
      }
      Cycle cy;
      cy.k = k;
      cy.line = r.line;
      cy.iface = std::string(r.iface);
      cy.pre.swap(pending);
      pending.clear();
      cycles.push_back(std::move(cy));
      have_sync = true;
      outputs_seen = false;
      continue;
    }
    if (!have_sync) continue;  // before the firmware's first SYNC
    Cycle& cy = cycles.back();
    if (is_firmware_input(probe, f)) {
      CanFrame g = f;
      g.timestamp_ns = r.time_ns;  // the recorded time stands in for the receive timestamp
      (outputs_seen ? pending : cy.late).push_back(g);
      continue;
    }
    if (!is_firmware_output(probe, f)) continue;
    outputs_seen = true;
    cy.outputs.push_back(f);
    cy.output_lines.push_back(r.line);
    cy.output_times.push_back(r.time_ns);
    take_recorded_telemetry(cy, f);
  }
  // A cycle without any output (the recording ended between its SYNC and its frames) cannot be compared.
  while (!cycles.empty() && cycles.back().outputs.empty()) cycles.pop_back();
  if (probe.kind() == drivers::ProfileKind::kCia402) cia402_cycles_from_telemetry(cycles);
  return cycles;
}

struct Fingerprints {
  std::uint32_t ours = 0;
  std::uint64_t seen = 0;
  std::uint64_t differ = 0;
};

// Lockstep replay as the loop receives (firmware/runtime/runtime_loop.cpp run_lockstep), for every profile
// (needed by cia402, whose cycles are not all alike: NMT, 22 SDOs per drive, the controlword walk, RPDO1s;
// native and vesc recordings replay identically through it, with the same first divergences):
//   - cycles are cut at the loop's SYNCs (one per cycle; a repeat of the same counter is the start-up retry
//     of SYNC(0)); k unwraps the profile's SYNC counter (DriverSet::sync_frame: native k mod 256, cia402
//     1 + k mod 240). Cycle k's outputs are the FirmwareCycle frames after SYNC(k) and before SYNC(k+1);
//   - the firmware-bound frames form ONE stream in recorded order (boot-ups, SDO responses, TPDOs,
//     heartbeats, EMCY, poses...): cycle k takes frames from where cycle k-1 stopped until the frame that
//     completes the answer (the replayed firmware's own answer_mask() / answer_bits(f, k): the state machine
//     says what it waits for, e.g. PoseHeading(k) before NMT start, both TPDO1s after), but never a frame
//     recorded after the cycle's first own frame (it was sent after process()); an answer that is not
//     complete by then was a lockstep timeout (plant_lost, as the loop tells the cycle);
//   - the last frames of the log are the loop's shut-down (DriverSet::shutdown(k + 1) after the last cycle
//     k: cia402 RPDO1 disable operation x2, SYNC, NMT stop x2): compared bit for bit as well.
// Frames recorded before the firmware's first SYNC are not fed (the firmware may not have listened yet).
int run_lockstep_stream(const std::vector<canlog::LogRecord>& recs, const runtime::CycleConfig& cc,
                        long long first_cycle, const std::string& log_path, const Fingerprints& fp) {
  const drivers::DriverSet probe(cc.drivers);

  // The shut-down: the last frames the firmware sent, when they are the profile's shut-down frames.
  const std::size_t exit_from = shutdown_start(recs, probe);

  // Cut at the SYNCs; the input stream.
  struct Input {
    CanFrame f;
    std::size_t at = 0;  // record index
  };
  std::vector<Input> inputs;
  std::vector<Cycle> cycles;
  std::size_t before_first_sync = 0;
  std::uint64_t sync_repeats = 0;
  std::uint8_t counter = 0;
  for (std::size_t i = 0; i < exit_from; ++i) {
    const canlog::LogRecord& r = recs[i];
    const CanFrame& f = r.frame;
    if (is_sync(f)) {
      const std::uint8_t c = f.data[0];
      std::uint64_t k = 0;
      if (cycles.empty()) {
        k = first_sync_cycle(probe, c, first_cycle);
      } else if (c == counter) {
        ++sync_repeats;  // the start-up retry of SYNC(0), or a SYNC sent again before its cycle ran
        continue;
      } else {
        k = next_sync_cycle(probe, c, cycles.back().k);
        if (cycles.back().bound == 0) cycles.back().bound = i;
      }
      counter = c;
      Cycle cy;
      cy.k = k;
      cy.line = r.line;
      cy.iface = std::string(r.iface);
      cycles.push_back(std::move(cy));
      continue;
    }
    if (cycles.empty()) {
      if (is_firmware_input(probe, f)) ++before_first_sync;
      continue;
    }
    Cycle& cy = cycles.back();
    if (is_firmware_input(probe, f)) {
      CanFrame g = f;
      g.timestamp_ns = 0;  // lockstep: ages from the counters, as wmr-firmware (rx_now 0)
      inputs.push_back({g, i});
      continue;
    }
    if (cy.bound == 0 && (is_firmware_output(probe, f) || is_firmware_loop_frame(f))) cy.bound = i;
    if (!is_firmware_output(probe, f)) continue;
    cy.outputs.push_back(f);
    cy.output_lines.push_back(r.line);
    cy.output_times.push_back(r.time_ns);
    take_recorded_telemetry(cy, f);
  }
  if (cycles.empty()) {
    std::fprintf(stderr, "wmr-replay: %s has no SYNC of the firmware (0x080): nothing to compare\n", log_path.c_str());
    return 2;
  }
  if (cycles.back().bound == 0) cycles.back().bound = exit_from;

  // Run: every cycle as the loop ran it.
  runtime::FirmwareCycle fw(cc);
  std::size_t p = 0;
  std::vector<CanFrame> in;
  std::uint64_t frames = 0, driver_frames = 0, timeouts = 0, inputs_fed = 0;
  std::uint64_t per_kind[4] = {0, 0, 0, 0};  // cia402: NMT, SDO requests, RPDO1, telemetry
  // One cycle on `state` with inputs[from, to): the loop's ring keeps the newest kRxBufferFrames.
  auto run_cycle = [&](runtime::FirmwareCycle& state, const Cycle& cy, std::size_t from, std::size_t to, bool timed_out,
                       Trial& t) {
    in.clear();
    for (std::size_t j = from; j < to; ++j) in.push_back(inputs[j].f);
    if (in.size() > runtime::kRxBufferFrames) {
      state.note_frames_dropped(in.size() - runtime::kRxBufferFrames);
      in.erase(in.begin(), in.end() - static_cast<std::ptrdiff_t>(runtime::kRxBufferFrames));
    }
    runtime::LoopTelemetry tel = cy.has_telemetry ? cy.telemetry : runtime::LoopTelemetry{};
    tel.plant_lost = timed_out;
    state.set_loop_telemetry(tel);
    t.n = state.process(cy.k, std::span<const CanFrame>(in.data(), in.size()), t.out, 0);
    while (t.matched < t.n && t.matched < cy.outputs.size() && same_content(t.out[t.matched], cy.outputs[t.matched])) {
      ++t.matched;
    }
    t.identical = t.matched == t.n && t.n == cy.outputs.size();
  };
  std::uint64_t late_answers = 0;
  for (std::size_t ci = 0; ci < cycles.size(); ++ci) {
    const Cycle& cy = cycles[ci];
    const unsigned mask = fw.drivers().answer_mask();
    unsigned seen = 0;
    const std::size_t from = p;
    while (seen != mask && p < inputs.size() && inputs[p].at < cy.bound) {
      seen |= fw.drivers().answer_bits(inputs[p].f, cy.k);
      ++p;
    }
    bool timed_out = seen != mask;
    Trial t;
    if (timed_out) {
      // A multicast bus on one host does not order frames causally for a third socket: the recorder may
      // queue the answer's last frame after the firmware's reaction to it (its kernel receive timestamp is
      // the earlier one). If frames recorded before the next cycle's first own frame complete the answer
      // AND the firmware given them reproduces the recorded outputs, that is what the loop received;
      // otherwise the wait timed out (plant_lost).
      const std::size_t limit = ci + 1 < cycles.size() ? cycles[ci + 1].bound : exit_from;
      std::size_t q = p;
      unsigned late_seen = seen;
      while (late_seen != mask && q < inputs.size() && inputs[q].at < limit) {
        late_seen |= fw.drivers().answer_bits(inputs[q].f, cy.k);
        ++q;
      }
      if (late_seen == mask) {
        runtime::FirmwareCycle trial_fw = fw;
        Trial late;
        run_cycle(trial_fw, cy, from, q, false, late);
        if (late.identical) {
          fw = trial_fw;
          t = late;
          p = q;
          timed_out = false;
          ++late_answers;
        }
      }
    }
    if (timed_out || !t.identical) {
      if (timed_out) ++timeouts;
      t = Trial{};
      run_cycle(fw, cy, from, p, timed_out, t);
    }
    inputs_fed += p - from;
    if (!t.identical) {
      if (explain_unreproducible(cycles.front(), static_cast<std::size_t>(&cy - cycles.data()), cc.period_s)) return 1;
      print_divergence(probe, cy, t, cc.period_s);
      std::printf("%zu cycles identical before it (inputs of this cycle: %zu, answer %s).\n",
                  static_cast<std::size_t>(&cy - cycles.data()), in.size(), timed_out ? "incomplete" : "complete");
      return 1;
    }
    frames += t.n;
    for (std::size_t j = 0; j < t.n; ++j) {
      const CanFrame& f = t.out[j];
      if (is_telemetry(f)) {
        ++per_kind[3];
        continue;
      }
      ++driver_frames;
      if (probe.cia402() != nullptr) {
        const drivers::FrameClass c = probe.classify(f);
        ++per_kind[f.id == co::kCobNmt ? 0 : c.role == drivers::FrameRole::kReconfigure ? 1 : 2];
      }
    }
  }

  // The shut-down frames after the last cycle.
  const std::uint64_t k_exit = cycles.back().k + 1;
  std::array<CanFrame, drivers::kMaxShutdownFrames> expect_off{};
  const std::size_t n_expect = fw.drivers().shutdown(k_exit, expect_off);
  std::string exit_note;
  if (exit_from == recs.size()) {
    exit_note = "shut-down frames: not in the log (the recording ended before the firmware)";
  } else {
    std::size_t j = 0;
    for (std::size_t i = exit_from; i < recs.size() && j < n_expect; ++i) {
      const CanFrame& f = recs[i].frame;
      if (!is_sync(f) && !is_firmware_output(probe, f)) continue;
      if (!same_content(f, expect_off[j])) {
        std::printf("DIVERGENCE in the shut-down after cycle k=%llu, frame %zu of %zu (log line %zu):\n",
                    static_cast<unsigned long long>(cycles.back().k), j, n_expect, recs[i].line);
        std::printf("  expected (log line %zu): %s   [%s %s]\n", recs[i].line,
                    line_of(f, recs[i].time_ns, recs[i].iface).c_str(), output_name(probe, f),
                    describe(probe, f).c_str());
        std::printf("  actual (firmware)     : %s   [%s %s]\n",
                    line_of(expect_off[j], recs[i].time_ns, recs[i].iface).c_str(), output_name(probe, expect_off[j]),
                    describe(probe, expect_off[j]).c_str());
        std::printf("%zu cycles identical before it.\n", cycles.size());
        return 1;
      }
      ++j;
    }
    char buf[160];
    std::snprintf(buf, sizeof buf, "shut-down: %zu frames identical (after cycle %llu)", j,
                  static_cast<unsigned long long>(cycles.back().k));
    exit_note = buf;
  }
  std::printf("identical: %zu cycles, %llu firmware frames compared (telemetry %s), %zu log frames", cycles.size(),
              static_cast<unsigned long long>(frames), cc.telemetry ? "on" : "off", recs.size());
  std::printf("; config fingerprint 0x%08x, %llu recorded ConfigFingerprint frames, %llu differ", fp.ours,
              static_cast<unsigned long long>(fp.seen), static_cast<unsigned long long>(fp.differ));
  std::printf("\n  lockstep stream (%s): cycles %llu..%llu, %llu driver frames", drivers::to_string(cc.drivers.kind),
              static_cast<unsigned long long>(cycles.front().k), static_cast<unsigned long long>(cycles.back().k),
              static_cast<unsigned long long>(driver_frames));
  if (probe.cia402() != nullptr) {
    std::printf(" (NMT %llu, SDO requests %llu, RPDO1 %llu)", static_cast<unsigned long long>(per_kind[0]),
                static_cast<unsigned long long>(per_kind[1]), static_cast<unsigned long long>(per_kind[2]));
  }
  std::printf(
      ", %llu inputs fed (%zu recorded, %zu before the first SYNC not fed), %llu SYNC repeats, %llu "
      "incomplete answers (plant_lost), %llu answers completed by frames recorded after the firmware's "
      "reaction; %s\n",
      static_cast<unsigned long long>(inputs_fed), inputs.size(), before_first_sync,
      static_cast<unsigned long long>(sync_repeats), static_cast<unsigned long long>(timeouts),
      static_cast<unsigned long long>(late_answers), exit_note.c_str());
  return 0;
}

}  // namespace

int run_through_firmware(const std::string& log_path, const FirmwareArgs& args, bool lenient) {
  Settings s{args};
  // The firmware's configuration, as wmr-firmware forms it: scenario < --config < flags.
  config::PaperScenario paper{};
  if (!config::parse_scenario(args.scenario.c_str(), paper)) {
    std::fprintf(stderr, "wmr-replay: unknown scenario '%s'\n", args.scenario.c_str());
    return 2;
  }
  static config::RobotConfig rc;
  rc = config::RobotConfig::paper(paper);
  if (!args.config.empty()) {
    const config::ConfigResult r = config::load_robot_config(args.config.c_str(), rc);
    if (!r.ok()) {
      std::fprintf(stderr, "wmr-replay: --config: %s\n", r.message);
      return 2;
    }
  }
  if (!apply_keys(args, rc)) return 2;
  // Real time only when --mode realtime is given (a recorded run's mode is not in its configuration file).
  s.realtime = rc.source[config::find_key("loop.mode")].kind == config::SourceKind::kFlag &&
               rc.mode == config::LoopModeSetting::kRealtime;
  runtime::CycleConfig cc;
  {
    const config::ConfigResult r = config::controller_config(rc, cc.controller);
    if (!r.ok()) {
      std::fprintf(stderr, "wmr-replay: --config: %s\n", r.message);
      return 2;
    }
  }
  cc.supervisor = rc.supervisor;
  cc.controller_reset = rc.controller_reset;
  cc.period_s = rc.period_s();  // t_k = k dt with dt = 1 / rate_hz, as in wmr-firmware
  // [drivers]: the one mapping of wmr-firmware (firmware/config/driver_config.hpp).
  drivers::DriverConfig driver_cfg;
  config::driver_config(rc, driver_cfg);
  if (!drivers::profile_available(driver_cfg.kind)) {
    std::fprintf(stderr, "wmr-replay: [drivers] profile: %s is not a driver profile of this firmware\n",
                 drivers::to_string(driver_cfg.kind));
    return 2;
  }
  if (driver_cfg.kind == drivers::ProfileKind::kCia402) {
    if (const char* why = drivers::Cia402Profile::check(driver_cfg.cia402)) {
      std::fprintf(stderr, "wmr-replay: %s\n", why);
      return 2;
    }
  }
  // [security] auth = cmac: the replayed firmware makes the CommandMac frames (0x203) with the same key file,
  // checked as wmr-firmware checks it, so that they are compared like every other output.
  static hal::protocol::secoc::CommandAuthenticator auth;  // outlives the cycle (NativeParams::auth)
  const bool mac_on = rc.auth == config::AuthMode::kCmac;
  if (mac_on) {
    if (driver_cfg.kind != drivers::ProfileKind::kNative) {
      std::fprintf(stderr, "wmr-replay: [security] auth = cmac needs [drivers] profile = native\n");
      return 2;
    }
    hal::protocol::secoc::Key key{};
    unsigned mode = 0;
    const hal::protocol::secoc::KeyFileError ke = hal::protocol::secoc::read_key_file(rc.key_file, key, mode);
    if (ke != hal::protocol::secoc::KeyFileError::kOk) {
      std::fprintf(stderr, "wmr-replay: [security] key_file %s: %s (mode %04o)\n", rc.key_file,
                   hal::protocol::secoc::to_string(ke), mode);
      return 2;
    }
    auth.set_key(key);
    driver_cfg.native.auth = &auth;
  }
  const std::uint32_t ours = config::fingerprint(rc);
  if (args.print_config) return config::print_config(rc, stdout) && std::fflush(stdout) == 0 ? 0 : 1;
  if (args.check_config) {
    std::printf("wmr-replay: configuration ok (%s), fingerprint 0x%08x\n",
                args.config.empty() ? args.scenario.c_str() : args.config.c_str(), ours);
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
    if (!is_std(r.frame) || r.frame.id != proto::kIdConfigFingerprint ||
        proto::decode(r.frame, m, dc) != proto::CodecStatus::kOk) {
      continue;
    }
    ++fingerprints;
    if (m.crc != ours) {
      if (fingerprint_mismatches == 0) theirs = m.crc;
      ++fingerprint_mismatches;
    }
  }
  if (fingerprint_mismatches > 0) {
    std::fprintf(
        stderr,
        "wmr-replay: warning: the recorded firmware ran configuration 0x%08x, this replay 0x%08x (%llu of %llu "
        "ConfigFingerprint frames differ): not the same robot configuration\n",
        theirs, ours, static_cast<unsigned long long>(fingerprint_mismatches),
        static_cast<unsigned long long>(fingerprints));
  }
  // CommandMac in the log and the authenticated mode of this replay must agree: without the key no replay
  // can make the recorded MACs; with it, a log recorded without the mode has none to compare.
  const auto macs =
      static_cast<unsigned long long>(std::count_if(recs.begin(), recs.end(), [](const canlog::LogRecord& r) {
        return is_std(r.frame) && r.frame.id == proto::kIdCommandMac;
      }));
  if (driver_cfg.kind == drivers::ProfileKind::kNative && macs > 0 && !mac_on) {
    std::printf(
        "NOT REPRODUCIBLE: the recording carries %llu CommandMac frames (0x203: [security] auth = cmac), a "
        "CMAC-AES128 over the commands with the robot's key; this replay runs without the authenticated "
        "mode, so it cannot make them. Give the recording's configuration: --config with [security] "
        "auth = cmac and key_file = the robot's key file.\n",
        macs);
    return 1;
  }
  if (mac_on && macs == 0) {
    std::printf(
        "NOT REPRODUCIBLE: [security] auth = cmac, but the recording has no CommandMac frame (0x203): it was "
        "recorded without the authenticated mode. Replay it without auth = cmac.\n");
    return 1;
  }
  const bool log_has_telemetry = std::any_of(recs.begin(), recs.end(), [](const canlog::LogRecord& r) {
    return is_std(r.frame) && (r.frame.id == proto::kIdControllerStatus || r.frame.id == proto::kIdControllerErrors);
  });
  cc.telemetry = args.telemetry < 0 ? log_has_telemetry : args.telemetry == 1;
  cc.counters_track_k = !s.realtime;  // as wmr-firmware: lockstep counters are k mod 256
  cc.drivers = driver_cfg;
  // Lockstep: the loop's own receive rule (run_lockstep_stream) for every profile, whenever the log has the
  // firmware's SYNCs; the cycle cutting below remains for real time and for logs without any SYNC (their
  // cycles start at MotorCommandR, native and vesc only).
  const bool has_sync =
      std::any_of(recs.begin(), recs.end(), [](const canlog::LogRecord& r) { return is_sync(r.frame); });
  const bool cia402 = driver_cfg.kind == drivers::ProfileKind::kCia402;
  if (!s.realtime && (cia402 || has_sync)) {
    return run_lockstep_stream(recs, cc, args.first_cycle, log_path,
                               Fingerprints{ours, fingerprints, fingerprint_mismatches});
  }
  const drivers::DriverSet answer_probe(driver_cfg);  // the profile: which frames are whose, which complete an answer

  // 1. Cut the log into cycles. A cycle starts with its MotorCommandR (the firmware's first output);
  //    k comes from the latest Sync (the loop sends Sync(k & 0xFF) at the start of cycle k; skipped
  //    real-time cycles advance k). Inputs: the firmware-bound frames since the previous cycle's outputs;
  //    in real time those recorded after Sync(k) are "late": the loop drained the bus right after
  //    sending Sync(k), so an unknown prefix of them was part of cycle k, the rest of cycle k+1.
  //    Lockstep (here only a log without any SYNC; with SYNCs run_lockstep_stream above): the loop stops
  //    receiving as soon as both MotorStatus frames of step k are in, so firmware-bound frames recorded
  //    after those two and before the cycle's MotorCommandR (e.g. a third node's EStop) were consumed by
  //    cycle k+1.
  std::vector<Cycle> cycles;
  if (cia402) {
    cycles = cut_realtime_at_syncs(recs, answer_probe, args.first_cycle);
  } else {
    std::vector<CanFrame> pre;
    std::vector<CanFrame> late;
    std::vector<CanFrame> after_answer;  // lockstep: inputs after the step's MotorStatus pair
    unsigned status_seen = 0;            // lockstep: bit 0 right, bit 1 left MotorStatus of step k
    std::uint64_t k = 0;
    std::uint64_t last_k = 0;
    bool have_sync = false;
    bool k_used = false;
    bool synced = false;     // a Sync since the last outputs
    bool exit_pair = false;  // the previous frame was the loop's exit MotorCommandR
    for (std::size_t i = 0; i < recs.size(); ++i) {
      const canlog::LogRecord& r = recs[i];
      const CanFrame& f = r.frame;
      if (is_std(f) && f.id == proto::kIdSync && f.dlc >= 1) {
        const std::uint32_t c = f.data[0];
        if (!have_sync) {
          k = args.first_cycle >= 0 ? static_cast<std::uint64_t>(args.first_cycle) : c;
          have_sync = true;
          k_used = false;
        } else if (k_used) {
          const std::uint64_t base = last_k + 1;
          k = base +
              ((c + kSyncCounterModulo - static_cast<std::uint32_t>(base % kSyncCounterModulo)) % kSyncCounterModulo);
          k_used = false;
        }  // else: a repeated Sync before the cycle ran (lockstep start-up retries)
        synced = true;
        continue;
      }
      if (is_firmware_input(answer_probe, f)) {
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
          if (have_sync) status_seen |= answer_probe.answer_bits(g, k);
        }
        continue;
      }
      if (!is_firmware_output(answer_probe, f)) continue;  // heartbeats, other nodes' traffic
      // The loop's exit frames (mode off, 0 V, to both drivers, on every way out of wmr-firmware) follow
      // the last cycle without a Sync of their own: not a cycle.
      if (have_sync && !synced && (is_cmd_r(answer_probe, f) || (is_cmd_l(answer_probe, f) && exit_pair))) {
        if (is_exit_off(answer_probe, f) && (is_cmd_l(answer_probe, f) || k_used)) {
          exit_pair = is_cmd_r(answer_probe, f);
          continue;
        }
      }
      if (is_cmd_r(answer_probe, f)) {
        if (have_sync) {
          if (k_used) k = last_k + 1;  // no Sync since the previous cycle
        } else {
          k = cycles.empty() ? (args.first_cycle >= 0 ? static_cast<std::uint64_t>(args.first_cycle) : 0) : last_k + 1;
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
  auto run_cycle = [&](runtime::FirmwareCycle& fw, const Cycle& cy, const std::vector<CanFrame>& carry,
                       std::size_t take) {
    std::vector<CanFrame> in;
    in.reserve(carry.size() + cy.pre.size() + take);
    in.insert(in.end(), carry.begin(), carry.end());
    in.insert(in.end(), cy.pre.begin(), cy.pre.end());
    in.insert(in.end(), cy.late.begin(), cy.late.begin() + static_cast<std::ptrdiff_t>(take));
    if (in.size() > runtime::kRxBufferFrames) {  // the loop's receive ring keeps the NEWEST frames
      fw.note_frames_dropped(in.size() - runtime::kRxBufferFrames);
      in.erase(in.begin(), in.end() - static_cast<std::ptrdiff_t>(runtime::kRxBufferFrames));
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
  std::vector<CanFrame> carry;  // late frames of the previous cycle that it did not consume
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
    if (explain_unreproducible(cycles.front(), deepest, cc.period_s)) return 1;
    print_divergence(answer_probe, cy, t, cc.period_s);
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
