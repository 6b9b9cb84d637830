// Prints the emulated CiA 402 drive's object dictionary (node id from argv[1], default 1): the format of
// ObjectDictionary::dump(), the same text as `wmr-emulator --dump-od`.
#include <cstdio>
#include <cstdlib>

#include "sim/drivers/cia402_drive.hpp"

int main(int argc, char** argv) {
  wmr::sim::drivers::Cia402DriveOptions o;
  if (argc > 1) o.node_id = static_cast<std::uint8_t>(std::atoi(argv[1]));
  const wmr::sim::drivers::Cia402Drive d(o);
  std::fputs(d.od().dump().c_str(), stdout);
  return 0;
}
