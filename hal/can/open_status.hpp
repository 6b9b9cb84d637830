// OpenStatus: why a bus could not be opened (errors as values; every backend's open() and open_bus()).
#pragma once

#include <cstdint>

namespace wmr::hal {

enum class OpenStatus : std::uint8_t {
  kOk = 0,
  kBadSpec,         // the bus string is not "socketcan:IFACE", "udp:GROUP[:PORT]" or "loopback"
  kBadAddress,      // UDP: not an IPv4 multicast group / bad port; SocketCAN: bad interface name
  kNoSuchInterface, // SocketCAN: the interface does not exist
  kUnsupported,     // the kernel has no AF_CAN (EAFNOSUPPORT) or the feature is missing
  kSocketError,     // socket() failed for another reason
  kConfigError,     // setsockopt()/fcntl() failed
  kBindError,       // bind() failed
  kJoinError,       // IP_ADD_MEMBERSHIP failed (no multicast route?)
  kHubFull,         // loopback: every endpoint slot of the hub is taken
  kAlreadyOpen,
};

[[nodiscard]] constexpr const char* to_string(OpenStatus s) {
  switch (s) {
    case OpenStatus::kOk: return "ok";
    case OpenStatus::kBadSpec: return "bad bus spec (expected socketcan:IFACE, udp:GROUP[:PORT] or loopback)";
    case OpenStatus::kBadAddress: return "bad address";
    case OpenStatus::kNoSuchInterface: return "no such interface";
    case OpenStatus::kUnsupported: return "not supported by this kernel";
    case OpenStatus::kSocketError: return "socket() failed";
    case OpenStatus::kConfigError: return "socket configuration failed";
    case OpenStatus::kBindError: return "bind() failed";
    case OpenStatus::kJoinError: return "joining the multicast group failed";
    case OpenStatus::kHubFull: return "loopback hub has no free endpoint";
    case OpenStatus::kAlreadyOpen: return "already open";
  }
  return "unknown";
}

}  // namespace wmr::hal
