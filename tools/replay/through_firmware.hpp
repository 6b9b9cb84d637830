// wmr-replay --through-firmware: regression replay of a recorded log through the firmware's cycle.
#pragma once

#include <string>
#include <vector>

namespace wmr::tools::replay {

inline constexpr long long kMaxFirstCycle = 1LL << 40;  // --first-cycle K in [0, kMaxFirstCycle]

// The firmware's side of a --through-firmware command line (wmr-replay parses the options).
struct FirmwareArgs {
  std::string scenario = "s1";  // --scenario
  std::string config;           // --config FILE (firmware/config; [plant] ignored as by wmr-firmware)
  bool print_config = false;
  bool check_config = false;
  int telemetry = -1;          // -1: from the log (ControllerStatus/Errors present); 0: --no-telemetry
  long long first_cycle = -1;  // -1: from the first Sync counter
  // The robot keys of the command line in order: key flags (--nu, --driver-profile ...) and --set, as
  // wmr-firmware takes them (firmware/config/options.hpp); option names the flag in messages.
  struct Key {
    std::string option, key, value;
  };
  std::vector<Key> keys;
};

// Checks the keys against the key table (type, range, across keys); prints one line naming the option
// and its range for the first bad one and returns false.
[[nodiscard]] bool check_settings(const FirmwareArgs& args);

// Returns the process exit code: 0 identical, 1 divergence, 2 usage/IO error.
int run_through_firmware(const std::string& log_path, const FirmwareArgs& args, bool lenient);

}  // namespace wmr::tools::replay
