// OpenStatus: why a bus could not be opened (errors as values; every backend's open() and open_bus()).
#pragma once

#include <cstdint>

namespace wmr::hal {

enum class OpenStatus : std::uint8_t {
  kOk = 0,
  kBadSpec,          // not a bus string of bus_factory.hpp's grammar (unknown scheme, empty)
  kBadAddress,       // UDP: not an IPv4/IPv6 multicast group / bad port; SocketCAN: bad interface name
  kNoSuchInterface,  // SocketCAN: the interface does not exist
  kUnsupported,      // the kernel has no AF_CAN (EAFNOSUPPORT) or the feature is missing
  kSocketError,      // socket() failed for another reason
  kConfigError,      // setsockopt()/fcntl() failed
  kBindError,        // bind() failed
  kJoinError,        // IP_ADD_MEMBERSHIP / IPV6_JOIN_GROUP failed (no multicast route?)
  kHubFull,          // loopback: every endpoint slot of the hub is taken
  kAlreadyOpen,
  kNoHub,         // loopback: no LoopbackHub given (BusOptions::hub)
  kConnectError,  // UDP: connect() of the sending socket to the group failed (no route to send to it)
};

[[nodiscard]] constexpr const char* to_string(OpenStatus s) {
  switch (s) {
    case OpenStatus::kOk:
      return "ok";
    case OpenStatus::kBadSpec:
      return "bad bus spec (expected socketcan:IFACE, IFACE, udp:GROUP[:PORT], udp_multicast[:GROUP], loopback)";
    case OpenStatus::kBadAddress:
      return "bad address";
    case OpenStatus::kNoSuchInterface:
      return "no such interface";
    case OpenStatus::kUnsupported:
      return "not supported by this kernel";
    case OpenStatus::kSocketError:
      return "socket() failed";
    case OpenStatus::kConfigError:
      return "socket configuration failed";
    case OpenStatus::kBindError:
      return "bind() failed";
    case OpenStatus::kJoinError:
      return "setsockopt(IP_ADD_MEMBERSHIP) failed: cannot join the multicast group (no multicast route? "
             "ip route add 224.0.0.0/4 dev lo)";
    case OpenStatus::kHubFull:
      return "loopback hub has no free endpoint";
    case OpenStatus::kAlreadyOpen:
      return "already open";
    case OpenStatus::kNoHub:
      return "loopback bus without an in-process hub";
    case OpenStatus::kConnectError:
      return "connect() of the sending socket to the multicast group failed (joined, but no route to send to it)";
  }
  return "unknown";
}

}  // namespace wmr::hal
