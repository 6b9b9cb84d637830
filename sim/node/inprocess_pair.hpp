// The lockstep pair in one process: wmr-sim's model of the vesc and cia402 wires.
//
// For [drivers] profile = vesc | cia402 the wire between the controller and the plant is a protocol with
// state (VESC: duty = u_a / V_in from the firmware's clamped, half-LSB-corrected STATUS_5 V_in, 1e-5 duty
// steps, STATUS frames one period old, a released motor coasting on its back-EMF; CiA 402: the NMT / SDO
// start-up and the controlword walk, cycles in which the supervisor does not drive and the controller is
// reset, the target torque in the drive's per-mille units, TPDO1 position and statusword). Rather than a
// second copy of those rules, wmr-sim runs the SAME code as the lockstep pair:
//   the firmware: runtime::FirmwareCycle in runtime::run_loop (LoopMode::kLockstep), configured from the
//     robot configuration as wmr-firmware configures it (firmware_cycle_config below);
//   the plant and the drivers: sim::node::Emulator in lockstep (sim/drivers' VescNode / Cia402Node), with
//     the options wmr-emulator takes from the same configuration (emulator_options below);
// over an in-process hal::LoopbackBus (one thread each; the lockstep protocol makes the result independent
// of their scheduling, as it is of two processes on a UDP bus). Row k of the log is the emulator's truth at
// t_k and the firmware's cycle k, merged as wmr-hil-log merges plant.csv and firmware.csv
// (sim/node/hil_log.hpp): scripts/run-main.sh's lockstep pair over UDP gives the same log.csv and
// metrics.json byte for byte (tests/drivers/rates_check.py, tests/localisation).
// Host-only. One pair per process at a time (run_loop's buffers are static).
#pragma once

#include <cstddef>
#include <string>

#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "sim/closed_loop.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/robot_config_host.hpp"

namespace wmr::sim::node {

// The cycle wmr-firmware runs for this robot configuration in lockstep (its [drivers], [localisation],
// [supervisor] and [loop] keys; controller: config::controller_config(rc)). Returns "" or a one-line reason
// (a cia402 configuration the profile refuses).
[[nodiscard]] std::string firmware_cycle_config(const config::RobotConfig& rc,
                                                const control::ControllerConfig& controller, runtime::CycleConfig& out);

// The options wmr-emulator takes from the configuration when no driver flag is given: the profile, the VESC
// ids, the CiA 402 node ids and gear ratio, the position counters' resolutions, the period and the steps of
// duration_s, no localisation node on wheel odometry (but for cia402, as scripts/run-main.sh runs it).
void emulator_options(const HostConfig& hc, EmulatorOptions& out);

struct PairResult {
  int firmware_status = 0;  // as wmr-firmware's exit status (hal/util/exit_status.hpp): 0, 1, 3, 4
  std::size_t rows = 0;     // merged rows (a firmware that stopped early: fewer than the steps)
  runtime::LoopResult loop = runtime::LoopResult::kDone;
  std::uint64_t commands_enabled = 0;  // firmware cycles that drove
  std::uint64_t first_driving_k = 0;   // the first cycle that drove (valid when commands_enabled > 0)
  std::string message;                 // why firmware_status != 0 (one line), else ""
};

// Runs the pair for hc.robot.duration_s (rows k = 0 .. round(duration / period) - 1) and streams every
// merged row to acc and, when given, to sink. Memory: both sides' rows are kept until the end (the
// emulator keeps its rows anyway): duration_s is limited to kMaxPairDuration_s by the caller.
[[nodiscard]] PairResult run_inprocess_pair(const HostConfig& hc, const control::ControllerConfig& controller,
                                            MetricsAccumulator& acc, RowSink* sink);

inline constexpr double kMaxPairDuration_s = 3600.0;  // as wmr-emulator's --tf limit

// One row of the HIL log from the emulator's row and the firmware's record of the same k (the columns
// wmr-hil-log takes from plant.csv and from firmware.csv).
[[nodiscard]] LogRow merged_row(const EmulatorRow& plant, const runtime::CycleRecord& firmware);

}  // namespace wmr::sim::node
