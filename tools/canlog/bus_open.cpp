// See bus_open.hpp.
#include "tools/canlog/bus_open.hpp"

#include "hal/can/loopback_bus.hpp"

namespace wmr::tools::canlog {

std::unique_ptr<hal::CanBus> open_bus(const std::string& spec, std::string& error) {
  if (spec == "loopback") {
    auto bus = std::make_unique<hal::LoopbackBus>();
    const hal::OpenStatus s = bus->open(hal::LoopbackHub::default_hub());
    if (s != hal::OpenStatus::kOk) {
      error = hal::to_string(s);
      return nullptr;
    }
    return bus;
  }
  // TODO(rec): hal's string factory (udp:, socketcan:) once it lands.
  error = "bus spec not supported yet";
  return nullptr;
}

std::string default_iface_name(const std::string& spec) {
  if (spec.rfind("socketcan:", 0) == 0) return spec.substr(10);
  if (spec.rfind("udp:", 0) == 0) return "udp0";
  if (spec == "loopback") return "lo0";
  return "can0";
}

bool is_actuating_bus(const std::string& spec) {
  return !(spec.rfind("udp:", 0) == 0 || spec == "loopback");
}

const char* bus_spec_help() { return "socketcan:IFACE | udp:GROUP[:PORT] | loopback"; }

}  // namespace wmr::tools::canlog
