// open_bus(): choose and open a CAN backend from one string, without heap. Grammar (README.md):
//   udp[:CHANNEL]               UdpMulticastBus (python-can udp_multicast wire format); CHANNEL is
//                               IPV4[:PORT] | IPV6 | [IPV6][:PORT]; "udp" / "udp:" = 239.74.163.2:43113
//   udp_multicast[:CHANNEL]     the same under python-can's interface name; empty channel = python-can's default
//                               channel, the IPv6 group ff15:7079:7468:6f6e:6465:6d6f:6d63:6173 (port 43113)
//   socketcan:IFACE | IFACE     SocketCanBus on IFACE (e.g. vcan0, can0); a bare name (ending in a digit)
//                               as candump takes it
//   loopback | virtual          in-process LoopbackBus on options.hub (python-can's "virtual")
// python-can's `-i INTERFACE -c CHANNEL` is the bus string "INTERFACE:CHANNEL".
// An unknown scheme (anything else with a ':') or an empty string: OpenStatus::kBadSpec (to_string() gives
// a readable message); a bad group, port or interface name: kBadAddress.
//
// Storage: a BusStorage holds exactly one backend IN PLACE (a std::variant of the three backend types, no
// allocation; ~7.5 KiB, mostly the UDP receive/send batches). It owns the bus: the bus closes when the
// storage is destroyed or reset(). Typical firmware use (static or stack storage, opened once at start):
//     static wmr::hal::BusStorage g_bus_storage;
//     wmr::hal::BusOptions opt; opt.rx_ids = wmr::hal::protocol::kFirmwareRxIds;
//     if (wmr::hal::open_bus(spec, g_bus_storage, opt) != wmr::hal::OpenStatus::kOk) { ...report... }
//     wmr::hal::CanBus& bus = *g_bus_storage.bus();
// The loopback backend needs a hub from the caller (options.hub; LoopbackHub::default_hub() is the
// process-wide one, 48 KiB): nothing links a hub into a program that never names one (wmr-firmware).
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <variant>

#include "hal/can/can_bus.hpp"
#include "hal/can/loopback_bus.hpp"
#include "hal/can/open_status.hpp"
#include "hal/can/socketcan_bus.hpp"
#include "hal/can/udp_multicast_bus.hpp"

namespace wmr::hal {

// The bus strings open_bus() takes, for --help texts (continuation lines indented for "  SPEC: %s").
inline constexpr const char* kBusSpecHelp =
    "socketcan:IFACE | IFACE (bare, ending in a digit: can0, vcan0) | udp[:GROUP[:PORT]] (239.74.163.2:43113)\n"
    "        | udp_multicast[:GROUP[:PORT]] (python-can's name; no group: its default "
    "ff15:7079:7468:6f6e:6465:6d6f:6d63:6173)\n"
    "        | loopback | virtual (python-can's name; in-process only). IPv6 with a port: [GROUP]:PORT";

enum class BusKind : std::uint8_t { kNone = 0, kLoopback, kUdpMulticast, kSocketCan };

struct BusSpec {
  BusKind kind = BusKind::kNone;
  // The UDP channel (kUdpDefaultGroupV6 for a bare "udp_multicast"), the SocketCAN interface, empty for
  // loopback. Points into the spec string (or at a constant).
  std::string_view argument;
};

// Splits and validates the spec string (no sockets). kBadSpec for an unknown scheme, kBadAddress for a
// bad UDP group/port or interface name.
[[nodiscard]] OpenStatus parse_bus_spec(std::string_view spec, BusSpec& out);

struct BusOptions {
  std::span<const std::uint32_t> rx_ids{};  // SocketCAN: kernel filters; UDP: user-space filter; empty = all
  LoopbackHub* hub = nullptr;               // loopback: the hub to attach to (nullptr: kUnsupported)
  bool deliver_error_frames = false;        // SocketCAN: hand error frames to the caller too
  int socketcan_sndbuf_bytes = 0;           // SocketCAN: SO_SNDBUF if > 0
};

class BusStorage {
 public:
  BusStorage() = default;
  BusStorage(const BusStorage&) = delete;
  BusStorage& operator=(const BusStorage&) = delete;

  // The open bus, nullptr if none.
  [[nodiscard]] CanBus* bus() { return bus_; }
  [[nodiscard]] const CanBus* bus() const { return bus_; }
  [[nodiscard]] BusKind kind() const { return kind_; }
  // Closes and destroys the held backend.
  void reset();

 private:
  friend OpenStatus open_bus(std::string_view spec, BusStorage& storage, const BusOptions& options);
  std::variant<std::monostate, LoopbackBus, UdpMulticastBus, SocketCanBus> holder_{};
  CanBus* bus_ = nullptr;
  BusKind kind_ = BusKind::kNone;
};

// Opens the bus named by spec into storage (any bus held before is closed first). On failure
// storage.bus() is nullptr.
[[nodiscard]] OpenStatus open_bus(std::string_view spec, BusStorage& storage, const BusOptions& options = {});

}  // namespace wmr::hal
