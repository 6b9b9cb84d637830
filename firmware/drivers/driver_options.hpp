// Command-line options of the driver profiles, shared by wmr-firmware, wmr-emulator and
// wmr-replay --through-firmware; they replace the robot configuration's [drivers] section (firmware/config):
//   --driver-profile native|vesc|cia402   (default native)
//   --vesc-ids R,L                       VESC controller ids of the right / left wheel, each in [0, 254], distinct (1,2)
//   --vesc-nominal-V V                   V_in until the first STATUS_5, in [1, 100] V (24)
//   --vesc-max-duty D                    duty clamp, in [0.01, 1] (0.95)
//   --vesc-status-timeout N              status older than N cycles: driver lost, in [1, 1000] (3)
//   --vesc-min-V V                       undervoltage fault below V_in = V, in [0, 100] V (0 = off; default 18)
//   --cia402-nodes R,L                   CANopen node ids of the right / left drive, in [1, 127], distinct, not 1-4 (5,6)
//   --cia402-torque-per-volt X           wheel torque per volt of u_a, in [0.01, 100] N m/V (1.92, Table II ka1)
//   --cia402-gear-ratio N                wheel torque / motor torque, in [1, 1000] (48)
//   --cia402-max-torque N                0x6072 max torque, in [1, 32767] per mille of rated (2000)
// Every number goes through hal/util/strict_number.hpp: a bad value is one line naming the option and the
// range (the caller exits 2). Header-only, no heap.
#pragma once

#include <cstdio>
#include <cstring>

#include "firmware/drivers/driver_set.hpp"
#include "hal/util/strict_number.hpp"

namespace wmr::drivers {

inline constexpr const char* kDriverOptionsUsage =
    "  --driver-profile P         motor drivers: native (wmr.dbc, default) | vesc | cia402\n"
    "  --vesc-ids R,L             VESC ids of the right / left wheel, each in [0, 254], distinct (default 1,2)\n"
    "  --vesc-nominal-V V         V_in until the first STATUS_5, in [1, 100] V (default 24)\n"
    "  --vesc-max-duty D          duty clamp, in [0.01, 1] (default 0.95)\n"
    "  --vesc-status-timeout N    VESC status older than N cycles = driver lost, in [1, 1000] (default 3)\n"
    "  --vesc-min-V V             VESC undervoltage fault below V, in [0, 100] V (0 = off; default 18)\n"
    "  --cia402-nodes R,L         CANopen node ids of the right / left drive, in [1, 127], distinct, not 1-4 (default 5,6)\n"
    "  --cia402-torque-per-volt X wheel torque per volt of u_a, in [0.01, 100] N m/V (default 1.92 = Table II ka1)\n"
    "  --cia402-gear-ratio N      wheel torque / motor torque, in [1, 1000] (default 48)\n"
    "  --cia402-max-torque N      0x6072 max torque written at start-up, in [1, 32767] per mille (default 2000)\n";

[[nodiscard]] inline bool parse_profile_kind(const char* s, ProfileKind& out) {
  if (std::strcmp(s, "native") == 0) {
    out = ProfileKind::kNative;
  } else if (std::strcmp(s, "vesc") == 0) {
    out = ProfileKind::kVesc;
  } else if (std::strcmp(s, "cia402") == 0) {
    out = ProfileKind::kCia402;
  } else {
    return false;
  }
  return true;
}

// "R,L": two distinct integers in [0, max_id] (no message: the callers print one line).
[[nodiscard]] inline bool parse_id_pair(const char* text, long long max_id, std::array<std::uint8_t, kWheels>& out) {
  if (text == nullptr) return false;
  const char* comma = std::strchr(text, ',');
  char first[16] = {};
  const std::size_t len = comma == nullptr ? 0 : static_cast<std::size_t>(comma - text);
  if (comma == nullptr || len == 0 || len >= sizeof first) return false;
  std::memcpy(first, text, len);
  long long r = 0;
  long long l = 0;
  if (util::parse_int(first, 0, max_id, r) != util::NumberError::kOk ||
      util::parse_int(comma + 1, 0, max_id, l) != util::NumberError::kOk || r == l) {
    return false;
  }
  out = {static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(l)};
  return true;
}

// "R,L": two integers in [0, 254], distinct.
[[nodiscard]] inline bool parse_vesc_ids(const char* prog, const char* option, const char* text,
                                         std::array<std::uint8_t, kWheels>& out) {
  constexpr long long kMaxId = 254;  // 255 is the VESC broadcast id
  if (text == nullptr) {
    std::fprintf(stderr, "%s: %s: value is missing\n", prog, option);
    return false;
  }
  if (!parse_id_pair(text, kMaxId, out)) {
    std::fprintf(stderr, "%s: %s: '%s' is not R,L (two distinct ids in [0, 254])\n", prog, option, text);
    return false;
  }
  return true;
}

// "R,L": two CANopen node ids in [1, 127], distinct, neither 3 (localisation) nor 4 (firmware heartbeat).
[[nodiscard]] inline bool parse_cia402_nodes(const char* prog, const char* option, const char* text,
                                             std::array<std::uint8_t, kWheels>& out) {
  std::array<std::uint8_t, kWheels> ids{};
  if (!parse_id_pair(text, 127, ids) || ids[0] < 1 || ids[1] < 1 ||
      ids[0] == 3 || ids[0] == 4 || ids[1] == 3 || ids[1] == 4) {
    std::fprintf(stderr, "%s: %s: '%s' is not R,L (two distinct node ids in [1, 127], not 3 or 4)\n", prog, option,
                 text == nullptr ? "" : text);
    return false;
  }
  out = ids;
  return true;
}

// One driver option at argv[i] (value() takes the next argument). matched: it was a driver option.
// Returns false on a bad value (one line printed).
template <typename ValueFn>
[[nodiscard]] bool take_driver_option(const char* prog, const char* a, ValueFn&& value, DriverConfig& cfg,
                                      bool& matched) {
  matched = true;
  if (std::strcmp(a, "--driver-profile") == 0) {
    const char* v = value();
    if (v == nullptr || !parse_profile_kind(v, cfg.kind)) {
      std::fprintf(stderr, "%s: %s: '%s' is not a driver profile (native, vesc, cia402)\n", prog, a,
                   v == nullptr ? "" : v);
      return false;
    }
    return true;
  }
  if (std::strcmp(a, "--vesc-ids") == 0) return parse_vesc_ids(prog, a, value(), cfg.vesc.ids);
  if (std::strcmp(a, "--vesc-nominal-V") == 0) return util::take_double(prog, a, value(), 1.0, 100.0, cfg.vesc.nominal_V);
  if (std::strcmp(a, "--vesc-max-duty") == 0) return util::take_double(prog, a, value(), 0.01, 1.0, cfg.vesc.max_duty);
  if (std::strcmp(a, "--vesc-min-V") == 0) return util::take_double(prog, a, value(), 0.0, 100.0, cfg.vesc.min_input_V);
  if (std::strcmp(a, "--vesc-status-timeout") == 0) {
    long long n = 0;
    if (!util::take_int(prog, a, value(), 1, 1000, n)) return false;
    cfg.vesc.status_timeout_cycles = static_cast<std::uint32_t>(n);
    return true;
  }
  if (std::strcmp(a, "--cia402-nodes") == 0) return parse_cia402_nodes(prog, a, value(), cfg.cia402.node_id);
  if (std::strcmp(a, "--cia402-torque-per-volt") == 0) {
    return util::take_double(prog, a, value(), 0.01, 100.0, cfg.cia402.torque_per_volt_Nm_per_V);
  }
  if (std::strcmp(a, "--cia402-gear-ratio") == 0) return util::take_double(prog, a, value(), 1.0, 1000.0, cfg.cia402.gear_ratio);
  if (std::strcmp(a, "--cia402-max-torque") == 0) {
    long long n = 0;
    if (!util::take_int(prog, a, value(), 1, 32767, n)) return false;
    cfg.cia402.max_torque_permille = static_cast<std::uint16_t>(n);
    return true;
  }
  matched = false;
  return true;
}

}  // namespace wmr::drivers
