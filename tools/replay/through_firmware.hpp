// wmr-replay --through-firmware: regression replay of a recorded log through the firmware's cycle.
#pragma once

#include <string>
#include <vector>

namespace wmr::tools::replay {

// Returns the process exit code: 0 identical, 1 divergence, 2 usage/IO error.
int run_through_firmware(const std::string& log_path, const std::vector<std::string>& settings, bool lenient);

}  // namespace wmr::tools::replay
