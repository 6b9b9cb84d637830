// Test helper: true only inside a private network namespace whose only interface is lo (what
// run_in_netns.sh creates). UDP multicast tests skip themselves anywhere else, so they can never send on
// the host network even when run by hand.
#pragma once

#include <fstream>
#include <string>

namespace wmr::test {

inline bool in_private_netns() {
  std::ifstream dev("/proc/self/net/dev");  // per network namespace
  if (!dev) return false;
  std::string line;
  int interfaces = 0;
  bool only_lo = true;
  int n = 0;
  while (std::getline(dev, line)) {
    if (++n <= 2) continue;  // two header lines
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string name = line.substr(0, colon);
    name.erase(0, name.find_first_not_of(' '));
    ++interfaces;
    if (name != "lo") only_lo = false;
  }
  return interfaces >= 1 && only_lo;
}

}  // namespace wmr::test
