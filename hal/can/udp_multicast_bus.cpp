#include "hal/can/udp_multicast_bus.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <ctime>

#include "hal/can/socket_util.hpp"

namespace wmr::hal {

namespace {

constexpr std::size_t kMaxGroupText = 15;  // "255.255.255.255"
constexpr std::uint32_t kMulticastMask = 0xF0000000U;
constexpr std::uint32_t kMulticastNet = 0xE0000000U;  // 224.0.0.0/4
constexpr std::uint32_t kMaxPort = 65535;

bool set_int_option(int fd, int level, int name, int value) {
  return setsockopt(fd, level, name, &value, sizeof value) == 0;
}

double realtime_s() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  constexpr double kNsToS = 1e-9;
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * kNsToS;
}

}  // namespace

OpenStatus parse_udp_channel(std::string_view channel, UdpMulticastConfig& out) {
  std::string_view group = channel;
  std::uint32_t port = kUdpDefaultPort;
  const std::size_t colon = channel.find(':');
  if (colon != std::string_view::npos) {
    // Plain pointer arithmetic instead of substr(): colon < size(), and no throwing path is compiled in.
    group = std::string_view(channel.data(), colon);
    const std::string_view p(channel.data() + colon + 1, channel.size() - colon - 1);
    if (p.empty() || p.size() > 5) return OpenStatus::kBadAddress;
    port = 0;
    for (char c : p) {
      if (c < '0' || c > '9') return OpenStatus::kBadAddress;
      port = port * 10U + static_cast<std::uint32_t>(c - '0');
    }
    if (port == 0 || port > kMaxPort) return OpenStatus::kBadAddress;
  }
  if (group.empty()) group = kUdpDefaultGroup;
  if (group.size() > kMaxGroupText) return OpenStatus::kBadAddress;
  char text[kMaxGroupText + 1] = {};
  for (std::size_t i = 0; i < group.size(); ++i) text[i] = group[i];
  in_addr a{};
  if (inet_pton(AF_INET, text, &a) != 1) return OpenStatus::kBadAddress;
  if ((ntohl(a.s_addr) & kMulticastMask) != kMulticastNet) return OpenStatus::kBadAddress;
  out.group = a;
  out.port = static_cast<std::uint16_t>(port);
  return OpenStatus::kOk;
}

OpenStatus UdpMulticastBus::open(const UdpMulticastConfig& config) {
  if (is_open()) return OpenStatus::kAlreadyOpen;
  if ((ntohl(config.group.s_addr) & kMulticastMask) != kMulticastNet || config.port == 0) {
    return OpenStatus::kBadAddress;
  }
  if (config.rx_ids.size() > kUdpMaxFilterIds) return OpenStatus::kConfigError;
  filter_count_ = config.rx_ids.size();
  for (std::size_t i = 0; i < filter_count_; ++i) filter_[i] = config.rx_ids[i];

  sockaddr_in group{};
  group.sin_family = AF_INET;
  group.sin_addr = config.group;
  group.sin_port = htons(config.port);

  const auto fail = [this](OpenStatus s) {
    close();
    return s;
  };

  // rx socket: bound to GROUP:PORT and joined.
  rx_fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (rx_fd_ < 0) return fail(OpenStatus::kSocketError);
  if (!set_int_option(rx_fd_, SOL_SOCKET, SO_REUSEADDR, 1)) return fail(OpenStatus::kConfigError);
  // Kernel receive timestamps are best effort (qemu-user rejects SO_TIMESTAMPNS): without them frames
  // carry timestamp_ns = 0 ("none"), and nothing in the firmware depends on frame timestamps.
  kernel_timestamps_ = set_int_option(rx_fd_, SOL_SOCKET, SO_TIMESTAMPNS, 1);
  (void)set_int_option(rx_fd_, SOL_SOCKET, SO_RCVBUF, config.rcvbuf_bytes);  // best effort
  (void)set_int_option(rx_fd_, IPPROTO_IP, IP_MULTICAST_ALL, 0);             // only our group
  if (bind(rx_fd_, reinterpret_cast<const sockaddr*>(&group), sizeof group) != 0) {
    return fail(OpenStatus::kBindError);
  }
  ip_mreq mreq{};
  mreq.imr_multiaddr = config.group;
  mreq.imr_interface.s_addr = htonl(INADDR_ANY);
  if (setsockopt(rx_fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
    return fail(OpenStatus::kJoinError);
  }

  // tx socket: ephemeral port, connected to the group so getsockname() tells our source address.
  tx_fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (tx_fd_ < 0) return fail(OpenStatus::kSocketError);
  if (!set_int_option(tx_fd_, IPPROTO_IP, IP_MULTICAST_TTL, config.ttl) ||
      !set_int_option(tx_fd_, IPPROTO_IP, IP_MULTICAST_LOOP, 1)) {
    return fail(OpenStatus::kConfigError);
  }
  if (connect(tx_fd_, reinterpret_cast<const sockaddr*>(&group), sizeof group) != 0) {
    return fail(OpenStatus::kJoinError);  // no route to the group (ENETUNREACH)
  }
  socklen_t len = sizeof tx_local_;
  if (getsockname(tx_fd_, reinterpret_cast<sockaddr*>(&tx_local_), &len) != 0) {
    return fail(OpenStatus::kConfigError);
  }
  return OpenStatus::kOk;
}

void UdpMulticastBus::close() {
  if (rx_fd_ >= 0) ::close(rx_fd_);
  if (tx_fd_ >= 0) ::close(tx_fd_);
  rx_fd_ = -1;
  tx_fd_ = -1;
  tx_local_ = sockaddr_in{};
}

bool UdpMulticastBus::accepted(std::uint32_t id, bool extended) const {
  if (filter_count_ == 0) return true;
  if (extended) return false;
  for (std::size_t i = 0; i < filter_count_; ++i) {
    if (filter_[i] == id) return true;
  }
  return false;
}

SendResult UdpMulticastBus::send(const CanFrame& frame) {
  if (tx_fd_ < 0) {
    ++counters_.tx_error;
    return SendResult::kError;
  }
  const std::size_t n = udp_wire::encode(frame, realtime_s(), tx_buf_.data(), tx_buf_.size());
  if (n == 0) {
    ++counters_.tx_error;
    return SendResult::kError;
  }
  const ssize_t sent = ::send(tx_fd_, tx_buf_.data(), n, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (sent == static_cast<ssize_t>(n)) {
    ++counters_.tx_ok;
    return SendResult::kOk;
  }
  const SendResult r = sent < 0 ? socket_util::map_send_errno(errno) : SendResult::kError;
  if (r == SendResult::kWouldBlock) {
    ++counters_.tx_would_block;
  } else {
    ++counters_.tx_error;
  }
  return r;
}

ReceiveResult UdpMulticastBus::receive(CanFrame& out, std::int64_t timeout_ns) {
  if (rx_fd_ < 0) return ReceiveResult::kError;
  const std::int64_t deadline = timeout_ns > 0 ? socket_util::monotonic_now_ns() + timeout_ns : 0;
  for (;;) {
    sockaddr_in from{};
    iovec iov{rx_buf_.data(), rx_buf_.size()};
    alignas(cmsghdr) std::uint8_t control[socket_util::kTimestampCmsgSpace] = {};
    msghdr msg{};
    msg.msg_name = &from;
    msg.msg_namelen = sizeof from;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = recvmsg(rx_fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      const ReceiveResult r = socket_util::map_receive_errno(errno);
      if (r != ReceiveResult::kTimeout) return r;
      const std::int64_t left = timeout_ns > 0 ? deadline - socket_util::monotonic_now_ns() : 0;
      if (left <= 0 || !socket_util::wait_readable(rx_fd_, left)) return ReceiveResult::kTimeout;
      continue;
    }
    if (from.sin_addr.s_addr == tx_local_.sin_addr.s_addr && from.sin_port == tx_local_.sin_port) {
      ++echoes_dropped_;  // our own datagram, looped back by IP_MULTICAST_LOOP
      continue;
    }
    if ((msg.msg_flags & MSG_TRUNC) != 0) {
      ++counters_.rx_rejected;
      return ReceiveResult::kRejected;
    }
    CanFrame f;
    if (udp_wire::decode(rx_buf_.data(), static_cast<std::size_t>(n), f) != udp_wire::WireStatus::kOk) {
      ++counters_.rx_rejected;
      return ReceiveResult::kRejected;
    }
    if (!f.error && !accepted(f.id, f.extended)) {
      ++filtered_;
      continue;
    }
    f.timestamp_ns = socket_util::timestamp_ns_from_cmsg(msg);
    if (f.error) ++counters_.error_frames;
    ++counters_.rx_ok;
    out = f;
    return ReceiveResult::kOk;
  }
}

}  // namespace wmr::hal
