#include "hal/can/bus_factory.hpp"

namespace wmr::hal {

namespace {

// Scheme names: ours, and python-can's interface names as aliases.
constexpr std::string_view kLoopback = "loopback";
constexpr std::string_view kVirtual = "virtual";  // python-can's in-process bus
constexpr std::string_view kUdp = "udp";
constexpr std::string_view kUdpMulticast = "udp_multicast";  // python-can
constexpr std::string_view kSocketCan = "socketcan";         // ours and python-can's

}  // namespace

OpenStatus parse_bus_spec(std::string_view spec, BusSpec& out) {
  if (spec.empty()) return OpenStatus::kBadSpec;
  const std::size_t colon = spec.find(':');
  const bool has_arg = colon != std::string_view::npos;
  const std::string_view scheme = has_arg ? std::string_view(spec.data(), colon) : spec;
  const std::string_view arg =
      has_arg ? std::string_view(spec.data() + colon + 1, spec.size() - colon - 1) : std::string_view{};
  BusSpec s;
  if (scheme == kLoopback || scheme == kVirtual) {
    if (has_arg) return OpenStatus::kBadSpec;  // one in-process hub, no channels
    s.kind = BusKind::kLoopback;
  } else if (scheme == kUdp || scheme == kUdpMulticast) {
    s.kind = BusKind::kUdpMulticast;
    // python-can's udp_multicast without a channel is its DEFAULT_GROUP_IPv6; our "udp" is the IPv4 group.
    s.argument = (arg.empty() && scheme == kUdpMulticast) ? kUdpDefaultGroupV6 : arg;
    UdpMulticastConfig probe;
    const OpenStatus st = parse_udp_channel(s.argument, probe);
    if (st != OpenStatus::kOk) return st;
  } else if (scheme == kSocketCan) {
    if (!has_arg) return OpenStatus::kBadAddress;  // an interface is needed
    s.kind = BusKind::kSocketCan;
    s.argument = arg;
    const OpenStatus st = check_iface_name(s.argument);
    if (st != OpenStatus::kOk) return st;
  } else if (!has_arg && spec.back() >= '0' && spec.back() <= '9') {
    // A bare interface name (can0, vcan0, slcan1), as candump and cansend take it. Only names ending in a
    // digit, as CAN interfaces are named: a typo ("lopback", "nonsense") stays a bad spec.
    s.kind = BusKind::kSocketCan;
    s.argument = spec;
    const OpenStatus st = check_iface_name(s.argument);
    if (st != OpenStatus::kOk) return OpenStatus::kBadSpec;
  } else {
    return OpenStatus::kBadSpec;
  }
  out = s;
  return OpenStatus::kOk;
}

void BusStorage::reset() {
  holder_.emplace<std::monostate>();
  bus_ = nullptr;
  kind_ = BusKind::kNone;
}

OpenStatus open_bus(std::string_view spec, BusStorage& storage, const BusOptions& options) {
  storage.reset();
  BusSpec parsed;
  OpenStatus st = parse_bus_spec(spec, parsed);
  if (st != OpenStatus::kOk) return st;
  CanBus* bus = nullptr;
  switch (parsed.kind) {
    case BusKind::kLoopback: {
      if (options.hub == nullptr) return OpenStatus::kNoHub;
      LoopbackBus& b = storage.holder_.emplace<LoopbackBus>();
      st = b.open(*options.hub);
      bus = &b;
      break;
    }
    case BusKind::kUdpMulticast: {
      UdpMulticastConfig cfg;
      st = parse_udp_channel(parsed.argument, cfg);
      cfg.rx_ids = options.rx_ids;
      UdpMulticastBus& b = storage.holder_.emplace<UdpMulticastBus>();
      if (st == OpenStatus::kOk) st = b.open(cfg);
      bus = &b;
      break;
    }
    case BusKind::kSocketCan: {
      SocketCanConfig cfg;
      cfg.iface = parsed.argument;
      cfg.rx_ids = options.rx_ids;
      cfg.deliver_error_frames = options.deliver_error_frames;
      cfg.sndbuf_bytes = options.socketcan_sndbuf_bytes;
      SocketCanBus& b = storage.holder_.emplace<SocketCanBus>();
      st = b.open(cfg);
      bus = &b;
      break;
    }
    case BusKind::kNone:
      return OpenStatus::kBadSpec;
  }
  if (st != OpenStatus::kOk) {
    storage.reset();
    return st;
  }
  storage.bus_ = bus;
  storage.kind_ = parsed.kind;
  return OpenStatus::kOk;
}

}  // namespace wmr::hal
