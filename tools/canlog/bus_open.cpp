// See bus_open.hpp. A thin owner around hal's open_bus() / BusStorage.
#include "tools/canlog/bus_open.hpp"

#include "hal/can/bus_factory.hpp"

namespace wmr::tools::canlog {
namespace {

// Owns the BusStorage (the backend in place) and forwards the CanBus interface to it.
class OwnedBus final : public HostBus {
 public:
  hal::BusStorage storage;
  [[nodiscard]] hal::SendResult send(const hal::CanFrame& f) override { return storage.bus()->send(f); }
  [[nodiscard]] hal::ReceiveResult receive(hal::CanFrame& out, std::int64_t timeout_ns) override {
    return storage.bus()->receive(out, timeout_ns);
  }
  [[nodiscard]] hal::BusState state() const override { return storage.bus()->state(); }
  [[nodiscard]] const hal::BusCounters& counters() const override { return storage.bus()->counters(); }
  void note_dropped() override { storage.bus()->note_dropped(); }
};

}  // namespace

std::unique_ptr<HostBus> open_bus(const std::string& spec, std::string& error, const OpenOptions& options) {
  auto bus = std::make_unique<OwnedBus>();
  hal::BusOptions opt{};
  opt.deliver_error_frames = options.want_error_frames;
  opt.hub = &hal::LoopbackHub::default_hub();  // "loopback": the process-wide in-process hub
  const hal::OpenStatus s = hal::open_bus(spec, bus->storage, opt);
  if (s != hal::OpenStatus::kOk || bus->storage.bus() == nullptr) {
    error = hal::to_string(s);
    return nullptr;
  }
  return bus;
}

std::string default_iface_name(const std::string& spec) {
  hal::BusSpec parsed{};
  if (hal::parse_bus_spec(spec, parsed) != hal::OpenStatus::kOk) return "can0";  // the open fails anyway
  switch (parsed.kind) {
    case hal::BusKind::kSocketCan:
      return std::string(parsed.argument);  // "socketcan:vcan0" and bare "vcan0" alike
    case hal::BusKind::kUdpMulticast:
      return "udp0";  // "udp:...", "udp_multicast:..."
    case hal::BusKind::kLoopback:
      return "lo0";  // "loopback", "virtual"
    case hal::BusKind::kNone:
      break;
  }
  return "can0";
}

// Classified by the same parser open_bus() uses, so every spelling of a simulation transport (udp,
// udp_multicast, loopback, virtual) counts as one; a spec that does not parse counts as actuating.
bool is_actuating_bus(const std::string& spec) {
  hal::BusSpec parsed{};
  if (hal::parse_bus_spec(spec, parsed) != hal::OpenStatus::kOk) return true;
  return !(parsed.kind == hal::BusKind::kUdpMulticast || parsed.kind == hal::BusKind::kLoopback);
}

const char* bus_spec_help() { return hal::kBusSpecHelp; }

}  // namespace wmr::tools::canlog
