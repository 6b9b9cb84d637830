// open_bus(): choose and open a CAN backend from one string, without heap.
//   "loopback"            in-process LoopbackBus on LoopbackHub::default_hub() (or options.hub)
//   "udp:GROUP[:PORT]"    UdpMulticastBus (python-can udp_multicast wire format); "udp:" = defaults
//                         239.74.163.2:43113
//   "socketcan:IFACE"     SocketCanBus on IFACE (e.g. vcan0, can0)
// Anything else: OpenStatus::kBadSpec (to_string() gives a readable message).
//
// Storage: a BusStorage holds exactly one backend IN PLACE (a std::variant of the three backend types, no
// allocation; 4.6 KiB, mostly the UDP receive buffer; a LoopbackHub is 48 KiB). It owns the bus: the bus closes when the
// storage is destroyed or reset(). Typical firmware use (static or stack storage, opened once at start):
//     static wmr::hal::BusStorage g_bus_storage;
//     wmr::hal::BusOptions opt; opt.rx_ids = wmr::hal::protocol::kFirmwareRxIds;
//     if (wmr::hal::open_bus(spec, g_bus_storage, opt) != wmr::hal::OpenStatus::kOk) { ...report... }
//     wmr::hal::CanBus& bus = *g_bus_storage.bus();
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

enum class BusKind : std::uint8_t { kNone = 0, kLoopback, kUdpMulticast, kSocketCan };

struct BusSpec {
  BusKind kind = BusKind::kNone;
  std::string_view argument;  // "GROUP[:PORT]" for udp, "IFACE" for socketcan, empty for loopback
};

// Splits and validates the spec string (no sockets). kBadSpec for an unknown scheme, kBadAddress for a
// bad UDP group/port or interface name.
[[nodiscard]] OpenStatus parse_bus_spec(std::string_view spec, BusSpec& out);

struct BusOptions {
  std::span<const std::uint32_t> rx_ids{};  // SocketCAN: kernel filters; UDP: user-space filter; empty = all
  LoopbackHub* hub = nullptr;               // loopback: nullptr = LoopbackHub::default_hub()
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
