#include "hal/can/bus_factory.hpp"

namespace wmr::hal {

namespace {
constexpr std::string_view kLoopback = "loopback";
constexpr std::string_view kUdpPrefix = "udp:";
constexpr std::string_view kSocketCanPrefix = "socketcan:";
}  // namespace

OpenStatus parse_bus_spec(std::string_view spec, BusSpec& out) {
  BusSpec s;
  if (spec == kLoopback) {
    s.kind = BusKind::kLoopback;
  } else if (spec.starts_with(kUdpPrefix)) {
    s.kind = BusKind::kUdpMulticast;
    s.argument = std::string_view(spec.data() + kUdpPrefix.size(), spec.size() - kUdpPrefix.size());
    UdpMulticastConfig probe;
    const OpenStatus st = parse_udp_channel(s.argument, probe);
    if (st != OpenStatus::kOk) return st;
  } else if (spec.starts_with(kSocketCanPrefix)) {
    s.kind = BusKind::kSocketCan;
    s.argument = std::string_view(spec.data() + kSocketCanPrefix.size(), spec.size() - kSocketCanPrefix.size());
    const OpenStatus st = check_iface_name(s.argument);
    if (st != OpenStatus::kOk) return st;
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
      LoopbackBus& b = storage.holder_.emplace<LoopbackBus>();
      st = b.open(options.hub != nullptr ? *options.hub : LoopbackHub::default_hub());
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
    case BusKind::kNone: return OpenStatus::kBadSpec;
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
