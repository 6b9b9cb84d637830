#include "sim/node/inprocess_pair.hpp"

#include <atomic>
#include <cmath>
#include <csignal>
#include <memory>
#include <thread>
#include <vector>

#include "firmware/config/driver_config.hpp"
#include "firmware/config/localisation_config.hpp"
#include "firmware/runtime/run_verdict.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "hal/can/loopback_bus.hpp"
#include "hal/clock/clock.hpp"
#include "hal/util/exit_status.hpp"
#include "sim/online_metrics.hpp"

namespace wmr::sim::node {

std::string firmware_cycle_config(const config::RobotConfig& rc, const control::ControllerConfig& controller,
                                  runtime::CycleConfig& cc) {
  cc = runtime::CycleConfig{};
  cc.controller = controller;
  wmr::drivers::DriverConfig d;
  config::driver_config(rc, d);  // the one mapping (firmware/config/driver_config.hpp), as wmr-firmware's
  if (rc.auth == config::AuthMode::kCmac && d.kind != wmr::drivers::ProfileKind::kNative) {
    return "[security] auth = cmac needs [drivers] profile = native";
  }
  cc.supervisor = rc.supervisor;
  cc.controller_reset = rc.controller_reset;
  cc.period_s = rc.period_s();
  cc.telemetry = true;
  cc.drivers = d;
  cc.pose_source = config::pose_source(rc);
  cc.odometry = config::odometry_params(rc);
  if (d.kind == wmr::drivers::ProfileKind::kCia402) {
    if (const char* why = wmr::drivers::Cia402Profile::check(cc.drivers.cia402)) return why;
  }
  cc.counters_track_k = true;  // lockstep: the emulator's counters are k mod 256
  cc.reset_nonce_seed = 0;     // the challenge nonces never reach the log
  return "";
}

void emulator_options(const HostConfig& hc, EmulatorOptions& eo) {
  const config::RobotConfig& rc = hc.robot;
  eo.mode = EmulatorMode::kLockstep;
  eo.driver_profile = static_cast<wmr::drivers::ProfileKind>(static_cast<std::uint8_t>(rc.driver_profile));
  eo.vesc.ids = {static_cast<std::uint8_t>(rc.vesc_right_id), static_cast<std::uint8_t>(rc.vesc_left_id)};
  if (eo.driver_profile == wmr::drivers::ProfileKind::kCia402) {
    eo.cia402.drive[0].node_id = static_cast<std::uint8_t>(rc.right_node_id);
    eo.cia402.drive[1].node_id = static_cast<std::uint8_t>(rc.left_node_id);
  }
  eo.cia402.drive[0].gear_ratio = rc.cia402_gear_ratio;
  eo.cia402.drive[1].gear_ratio = rc.cia402_gear_ratio;
  const localisation::CounterScaling scaling = config::counter_scaling(rc);
  eo.native_counts_per_wheel_rev = localisation::counts_per_wheel_rev(wmr::drivers::ProfileKind::kNative, scaling);
  eo.vesc_counts_per_wheel_rev = localisation::counts_per_wheel_rev(wmr::drivers::ProfileKind::kVesc, scaling);
  eo.cia402.drive[0].increments_per_motor_rev = static_cast<std::int32_t>(rc.cia402_increments_per_rev);
  eo.cia402.drive[1].increments_per_motor_rev = static_cast<std::int32_t>(rc.cia402_increments_per_rev);
  eo.period_s = rc.period_s();
  eo.steps = static_cast<std::uint64_t>(std::llround(rc.duration_s / eo.period_s));
  eo.duration_s = rc.duration_s;
  eo.check_config_fingerprint = true;
  eo.config_fingerprint = config::fingerprint(rc);
  eo.lockstep_spin_ns = 0;
  // scripts/run-main.sh on wheel odometry: no localisation node (a cia402 emulator keeps it: ignored).
  eo.localisation = !(config::pose_source(rc) == localisation::PoseSource::kOdometry &&
                      eo.driver_profile != wmr::drivers::ProfileKind::kCia402);
}

LogRow merged_row(const EmulatorRow& p, const runtime::CycleRecord& f) {
  LogRow row;
  row.t_s = p.t_s;
  row.q = p.q;
  row.v = p.v;
  row.y_true_m = p.y_true_m;
  row.yd_m = p.yd_m;
  row.e_m = p.e_m;
  row.u_as_V = p.u_as_V;
  row.y_meas_m = f.meas.y_m;
  row.phi_meas_rad = f.meas.phi_rad;
  row.u_a_V = f.ctrl.u_V;
  row.theta_hat = f.ctrl.theta_hat;
  row.rho_hat = f.ctrl.rho_hat;
  row.yhat_m = f.ctrl.yhat_m;
  row.yhat_dot_mps = f.ctrl.yhat_dot_mps;
  row.status = static_cast<std::uint8_t>(f.step);
  return row;
}

namespace {

struct Records {
  std::vector<runtime::CycleRecord> rows;
  static void observe(void* ctx, const runtime::CycleRecord& rec, const runtime::FirmwareCycle& /*cycle*/,
                      const runtime::CycleTiming& /*timing*/) {
    static_cast<Records*>(ctx)->rows.push_back(rec);
  }
};

}  // namespace

PairResult run_inprocess_pair(const HostConfig& hc, const control::ControllerConfig& controller,
                              MetricsAccumulator& acc, RowSink* sink) {
  PairResult res;
  const config::RobotConfig& rc = hc.robot;
  auto cc = std::make_unique<runtime::CycleConfig>();
  if (std::string why = firmware_cycle_config(rc, controller, *cc); !why.empty()) {
    res.firmware_status = util::kExitUsage;
    res.message = why;
    return res;
  }
  runtime::LoopOptions lo;
  lo.mode = runtime::LoopMode::kLockstep;
  lo.period_ns = rc.period_ns();
  lo.config_fingerprint = config::fingerprint(rc);
  lo.config_rate_hz = static_cast<std::uint16_t>(rc.rate_hz);
  lo.lockstep_timeout_ns = rc.lockstep_timeout_ms * 1'000'000LL;
  lo.max_lockstep_timeouts = static_cast<std::uint64_t>(rc.max_lockstep_timeouts);
  lo.lockstep_spin_ns = 0;
  lo.heartbeat_every_cycles = config::heartbeat_every_cycles(cc->drivers.kind);  // as wmr-firmware
  const long long n = std::llround(rc.duration_s / cc->period_s);
  lo.cycles = static_cast<std::uint64_t>(n > 0 ? n : 1);

  EmulatorOptions eo;
  emulator_options(hc, eo);
  Plant plant(hc.plant_params(), hc.plant.options, hc.initial_pose);
  Emulator emu(plant, controller.trajectory, eo);
  auto cycle = std::make_unique<runtime::FirmwareCycle>(*cc);

  hal::LoopbackHub hub;
  hal::LoopbackBus fw_bus(hub);
  hal::LoopbackBus emu_bus(hub);
  hal::SteadyClock clock;
  volatile std::sig_atomic_t emu_stop = 0;
  int emu_rc = 0;
  std::thread emulator([&] { emu_rc = emu.run(emu_bus, clock, &emu_stop); });

  Records records;
  records.rows.reserve(static_cast<std::size_t>(lo.cycles));
  runtime::LoopStats stats;
  runtime::CycleObserver obs{&Records::observe, &records};
  res.loop = runtime::run_loop(*cycle, fw_bus, clock, lo, stats, nullptr, obs);
  // A complete run: the emulator ends by itself after its last step (the last commands are on the bus).
  // Otherwise it would wait for Syncs that never come: stopped.
  if (res.loop != runtime::LoopResult::kDone) emu_stop = 1;
  emulator.join();

  const std::vector<EmulatorRow>& plant_rows = emu.rows();
  for (std::size_t i = 0; i < plant_rows.size() && i < records.rows.size(); ++i) {
    const LogRow row = merged_row(plant_rows[i], records.rows[i]);
    acc.add(row);
    if (sink != nullptr) sink->row(row);
    ++res.rows;
  }
  res.commands_enabled = cycle->counters().commands_enabled;
  for (const runtime::CycleRecord& r : records.rows) {
    if (r.mode == hal::protocol::MotorMode::kVoltage) {
      res.first_driving_k = r.k;
      break;
    }
  }
  const runtime::RunVerdict verdict = runtime::run_verdict(*cycle);
  switch (res.loop) {
    case runtime::LoopResult::kDone:
      if (verdict.failed()) {
        res.firmware_status = util::kExitNeverDrove;
        res.message = std::string("the firmware ") + (verdict.never_drove ? "never drove" : "ended in a fault") + " (" +
                      supervisor::to_string(cycle->last().decision.reason) + ")";
      }
      break;
    case runtime::LoopResult::kPlantLost:
      res.firmware_status = util::kExitPlantLost;
      res.message = "plant lost (no answer to Sync)";
      break;
    default:
      res.firmware_status = util::kExitRuntimeError;
      res.message = std::string("lockstep loop ended: ") + runtime::to_string(res.loop);
      break;
  }
  if (emu_rc != 0 && res.firmware_status == 0) {
    res.firmware_status = util::kExitRuntimeError;
    res.message = "the emulator ended early";
  }
  return res;
}

}  // namespace wmr::sim::node
