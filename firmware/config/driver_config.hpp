// The [drivers] and [bus] node-id keys of a RobotConfig as the driver profiles take them
// (firmware/drivers): the one mapping, used by wmr-firmware and wmr-replay --through-firmware alike.
// [security] (the native profile's CommandAuthenticator) is not part of it: the key file is read by the
// program that owns the authenticator.
#pragma once

#include <cstdint>

#include "firmware/config/robot_config.hpp"
#include "firmware/drivers/cia402_heartbeat.hpp"
#include "firmware/drivers/driver_set.hpp"
#include "firmware/runtime/runtime_loop.hpp"

namespace wmr::config {

static_assert(static_cast<int>(DriverProfileKind::kNative) == static_cast<int>(drivers::ProfileKind::kNative));
static_assert(static_cast<int>(DriverProfileKind::kVesc) == static_cast<int>(drivers::ProfileKind::kVesc));
static_assert(static_cast<int>(DriverProfileKind::kCia402) == static_cast<int>(drivers::ProfileKind::kCia402));

// How often the firmware sends its heartbeat (0x704), in cycles: cia402 every cycle (the drives' heartbeat
// consumer 0x1016 is a few periods, firmware/drivers/cia402_heartbeat.hpp), the other profiles every
// runtime::kHeartbeatEveryCycles.
inline std::uint64_t heartbeat_every_cycles(drivers::ProfileKind kind) {
  return kind == drivers::ProfileKind::kCia402 ? drivers::kCia402MasterHeartbeatEveryCycles
                                               : runtime::kHeartbeatEveryCycles;
}

// Writes every field of `out` the configuration decides; out.native.auth is left as it is.
inline void driver_config(const RobotConfig& cfg, drivers::DriverConfig& out) {
  out.kind = static_cast<drivers::ProfileKind>(static_cast<std::uint8_t>(cfg.driver_profile));
  drivers::VescParams& v = out.vesc;
  v.ids = {static_cast<std::uint8_t>(cfg.vesc_right_id), static_cast<std::uint8_t>(cfg.vesc_left_id)};
  v.nominal_V = cfg.vesc_nominal_V;
  v.max_duty = cfg.vesc_max_duty;
  v.status_timeout_cycles = cfg.vesc_status_timeout_cycles;
  v.min_input_V = cfg.vesc_min_input_V;
  v.max_input_V = cfg.vesc_max_input_V;
  v.vin_step_max_V = cfg.vesc_vin_step_max_V;
  v.vin_agree_V = cfg.vesc_vin_agree_V;
  drivers::Cia402Params& c = out.cia402;
  // [bus] right_node_id / left_node_id are the CANopen node ids with profile = cia402 (the native ids else).
  if (out.kind == drivers::ProfileKind::kCia402) {
    c.node_id = {static_cast<std::uint8_t>(cfg.right_node_id), static_cast<std::uint8_t>(cfg.left_node_id)};
  }
  c.torque_per_volt_Nm_per_V = cfg.cia402_torque_per_volt_Nm_per_V;
  c.gear_ratio = cfg.cia402_gear_ratio;
  c.max_torque_permille = static_cast<std::uint16_t>(cfg.cia402_max_torque_permille);
  // The master's timeouts are counted in cycles of the loop period; the drives' heartbeat consumer (0x1016)
  // and producer (0x1017) times derive from the firmware's heartbeat period.
  c.period_s = cfg.period_s();
  c.master_heartbeat_period_s = cfg.period_s() * static_cast<double>(heartbeat_every_cycles(out.kind));
}

}  // namespace wmr::config
