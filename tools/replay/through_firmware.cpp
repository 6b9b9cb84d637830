// See through_firmware.hpp.
#include "tools/replay/through_firmware.hpp"

#include <cstdio>

namespace wmr::tools::replay {

int run_through_firmware(const std::string& log_path, const std::vector<std::string>& /*settings*/, bool /*lenient*/) {
  std::fprintf(stderr, "wmr-replay: --through-firmware %s: not implemented yet\n", log_path.c_str());
  return 2;
}

}  // namespace wmr::tools::replay
