// Opening a bus from its one-string spec for the host tools (wmr-record, wmr-replay), on top of
// hal's factory (hal/can/bus_factory.hpp). Host-only: returns an owning pointer and an error text.
#pragma once

#include <memory>
#include <string>

#include "hal/can/can_bus.hpp"

namespace wmr::tools::canlog {

struct OpenOptions {
  bool want_error_frames = false;  // SocketCAN: deliver error frames (the recorder wants them)
};

// A bus the host tools own through a pointer. hal::CanBus has a protected non-virtual destructor (robot
// code never deletes a bus, so it needs no operator delete); host owners delete through this base.
class HostBus : public hal::CanBus {
 public:
  virtual ~HostBus() = default;
};

// A bus string of hal::open_bus(): "socketcan:IFACE", a bare "can0", "udp:GROUP[:PORT]", python-can's
// "udp_multicast[:GROUP]" and "virtual", or "loopback" (in-process only); bus_spec_help() lists them.
[[nodiscard]] std::unique_ptr<HostBus> open_bus(const std::string& spec, std::string& error,
                                                const OpenOptions& options = {});

// The interface name written into candump logs for frames from this bus: the SocketCAN interface,
// "udp0" for UDP multicast, "lo0" for loopback.
[[nodiscard]] std::string default_iface_name(const std::string& spec);

// True when frames sent to this bus may reach real motor drivers: SocketCAN (and anything that is
// not a known simulation transport). Replay withholds actuation frames from such buses by default.
[[nodiscard]] bool is_actuating_bus(const std::string& spec);

[[nodiscard]] const char* bus_spec_help();

}  // namespace wmr::tools::canlog
