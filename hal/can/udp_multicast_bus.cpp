#include "hal/can/udp_multicast_bus.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/filter.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace wmr::hal {

namespace {

constexpr std::size_t kMaxGroupText = 45;  // INET6_ADDRSTRLEN - 1
constexpr std::uint32_t kMulticastMask = 0xF0000000U;
constexpr std::uint32_t kMulticastNet = 0xE0000000U;  // 224.0.0.0/4
constexpr std::uint8_t kMulticastV6Prefix = 0xFF;     // ff00::/8
constexpr std::uint32_t kMaxPort = 65535;
constexpr std::size_t kMaxPortDigits = 5;
constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kNsPerUs = 1000;

bool set_int_option(int fd, int level, int name, int value) {
  return setsockopt(fd, level, name, &value, sizeof value) == 0;
}

double realtime_s() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  constexpr double kNsToS = 1e-9;
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * kNsToS;
}

bool is_multicast_v4(in_addr a) { return (ntohl(a.s_addr) & kMulticastMask) == kMulticastNet; }
bool is_multicast_v6(const in6_addr& a) { return a.s6_addr[0] == kMulticastV6Prefix; }

// "1".."65535", digits only.
bool parse_port(std::string_view p, std::uint16_t& out) {
  if (p.empty() || p.size() > kMaxPortDigits) return false;
  std::uint32_t port = 0;
  for (char c : p) {
    if (c < '0' || c > '9') return false;
    port = port * 10U + static_cast<std::uint32_t>(c - '0');
  }
  if (port == 0 || port > kMaxPort) return false;
  out = static_cast<std::uint16_t>(port);
  return true;
}

// inet_pton on a string_view (copied into a terminated buffer; no heap).
bool parse_addr(int family, std::string_view text, void* out) {
  if (text.empty() || text.size() > kMaxGroupText) return false;
  char buf[kMaxGroupText + 1] = {};
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\0') return false;
    buf[i] = text[i];
  }
  return inet_pton(family, buf, out) == 1;
}

std::size_t count_colons(std::string_view s) {
  std::size_t n = 0;
  for (char c : s) n += c == ':' ? 1U : 0U;
  return n;
}

}  // namespace

OpenStatus parse_udp_channel(std::string_view channel, UdpMulticastConfig& out) {
  UdpMulticastConfig c = out;
  c.port = kUdpDefaultPort;
  std::string_view group = channel;
  bool v6 = false;
  if (!channel.empty() && channel.front() == '[') {
    // [IPV6] or [IPV6]:PORT
    const std::size_t close = channel.find(']');
    if (close == std::string_view::npos) return OpenStatus::kBadAddress;
    group = std::string_view(channel.data() + 1, close - 1);
    const std::string_view rest(channel.data() + close + 1, channel.size() - close - 1);
    if (!rest.empty()) {
      if (rest.front() != ':' || !parse_port(std::string_view(rest.data() + 1, rest.size() - 1), c.port)) {
        return OpenStatus::kBadAddress;
      }
    }
    v6 = true;
  } else if (count_colons(channel) > 1) {
    v6 = true;  // a bare IPv6 address (python-can's channel), default port
  } else {
    const std::size_t colon = channel.find(':');
    if (colon != std::string_view::npos) {
      // Plain pointer arithmetic instead of substr(): colon < size(), and no throwing path is compiled in.
      group = std::string_view(channel.data(), colon);
      if (!parse_port(std::string_view(channel.data() + colon + 1, channel.size() - colon - 1), c.port)) {
        return OpenStatus::kBadAddress;
      }
    }
    if (group.empty()) group = kUdpDefaultGroup;
  }
  if (v6) {
    in6_addr a{};
    if (!parse_addr(AF_INET6, group, &a) || !is_multicast_v6(a)) return OpenStatus::kBadAddress;
    c.family = AF_INET6;
    c.group6 = a;
  } else {
    in_addr a{};
    if (!parse_addr(AF_INET, group, &a) || !is_multicast_v4(a)) return OpenStatus::kBadAddress;
    c.family = AF_INET;
    c.group = a;
  }
  out = c;
  return OpenStatus::kOk;
}

OpenStatus UdpMulticastBus::open(const UdpMulticastConfig& config) {
  if (is_open()) return OpenStatus::kAlreadyOpen;
  const bool v6 = config.family == AF_INET6;
  if (config.family != AF_INET && !v6) return OpenStatus::kBadAddress;
  if ((v6 ? !is_multicast_v6(config.group6) : !is_multicast_v4(config.group)) || config.port == 0) {
    return OpenStatus::kBadAddress;
  }
  if (config.rx_ids.size() > kUdpMaxFilterIds) return OpenStatus::kConfigError;
  filter_count_ = config.rx_ids.size();
  for (std::size_t i = 0; i < filter_count_; ++i) filter_[i] = config.rx_ids[i];
  family_ = config.family;

  SockAddr group{};
  socklen_t group_len = 0;
  if (v6) {
    group.v6.sin6_family = AF_INET6;
    group.v6.sin6_addr = config.group6;
    group.v6.sin6_port = htons(config.port);
    group_len = sizeof group.v6;
  } else {
    group.v4.sin_family = AF_INET;
    group.v4.sin_addr = config.group;
    group.v4.sin_port = htons(config.port);
    group_len = sizeof group.v4;
  }
  const int ip_level = v6 ? IPPROTO_IPV6 : IPPROTO_IP;

  const auto fail = [this](OpenStatus s) {
    close();
    return s;
  };

  // rx socket: bound to GROUP:PORT and joined. Blocking, so that receive() can wait inside recvmmsg()
  // (SO_RCVTIMEO bounds each wait); every poll passes MSG_DONTWAIT.
  rx_fd_ = socket(config.family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (rx_fd_ < 0) return fail(OpenStatus::kSocketError);
  if (!set_int_option(rx_fd_, SOL_SOCKET, SO_REUSEADDR, 1)) return fail(OpenStatus::kConfigError);
  // Kernel receive timestamps are best effort (qemu-user rejects SO_TIMESTAMPNS): without them frames
  // carry timestamp_ns = 0 ("none"), and nothing in the firmware depends on frame timestamps.
  kernel_timestamps_ = set_int_option(rx_fd_, SOL_SOCKET, SO_TIMESTAMPNS, 1);
  (void)set_int_option(rx_fd_, SOL_SOCKET, SO_RCVBUF, config.rcvbuf_bytes);  // best effort
  // Only our group (best effort: IPV6_MULTICAST_ALL needs Linux 4.20).
  (void)set_int_option(rx_fd_, ip_level, v6 ? IPV6_MULTICAST_ALL : IP_MULTICAST_ALL, 0);
  timeval slice{};
  slice.tv_sec = static_cast<time_t>(kRxWaitSlice_ns / kNsPerS);
  slice.tv_usec = static_cast<suseconds_t>((kRxWaitSlice_ns % kNsPerS) / kNsPerUs);
  blocking_wait_ = setsockopt(rx_fd_, SOL_SOCKET, SO_RCVTIMEO, &slice, sizeof slice) == 0;
  if (!blocking_wait_ && fcntl(rx_fd_, F_SETFL, O_NONBLOCK) != 0) return fail(OpenStatus::kConfigError);
  if (bind(rx_fd_, &group.sa, group_len) != 0) return fail(OpenStatus::kBindError);
  if (v6) {
    ipv6_mreq mreq{};
    mreq.ipv6mr_multiaddr = config.group6;
    mreq.ipv6mr_interface = 0;  // the route decides, as python-can
    if (setsockopt(rx_fd_, IPPROTO_IPV6, IPV6_JOIN_GROUP, &mreq, sizeof mreq) != 0) {
      return fail(OpenStatus::kJoinError);
    }
  } else {
    ip_mreq mreq{};
    mreq.imr_multiaddr = config.group;
    mreq.imr_interface.s_addr = htonl(INADDR_ANY);
    if (setsockopt(rx_fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
      return fail(OpenStatus::kJoinError);
    }
  }

  // tx socket: ephemeral port, connected to the group so getsockname() tells our source address.
  tx_fd_ = socket(config.family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (tx_fd_ < 0) return fail(OpenStatus::kSocketError);
  if (!set_int_option(tx_fd_, ip_level, v6 ? IPV6_MULTICAST_HOPS : IP_MULTICAST_TTL, config.ttl) ||
      !set_int_option(tx_fd_, ip_level, v6 ? IPV6_MULTICAST_LOOP : IP_MULTICAST_LOOP, 1)) {
    return fail(OpenStatus::kConfigError);
  }
  if (connect(tx_fd_, &group.sa, group_len) != 0) {
    return fail(OpenStatus::kConnectError);  // no route to send to the group (ENETUNREACH, a policy rule)
  }
  socklen_t len = sizeof tx_local_;
  if (getsockname(tx_fd_, &tx_local_.sa, &len) != 0) return fail(OpenStatus::kConfigError);
  // The id part needs the echo part (one program per socket); without the echo filter both stay in user space.
  const bool id_filter = config.kernel_id_filter && filter_count_ > 0;
  kernel_echo_filter_ = config.kernel_echo_filter && attach_echo_filter(id_filter);
  kernel_id_filter_ = kernel_echo_filter_ && id_filter;

  for (std::size_t i = 0; i < kRxBatch; ++i) {
    rx_iov_[i] = iovec{rx_slots_[i].data(), rx_slots_[i].size()};
    msghdr& h = rx_msgs_[i].msg_hdr;
    h.msg_name = &rx_from_[i];
    h.msg_iov = &rx_iov_[i];
    h.msg_iovlen = 1;
    h.msg_control = rx_control_[i].bytes;
  }
  for (std::size_t i = 0; i < kTxBatch; ++i) {
    msghdr& h = tx_msgs_[i].msg_hdr;
    h.msg_iov = &tx_iov_[i];
    h.msg_iovlen = 1;
  }
  rx_next_ = 0;
  rx_count_ = 0;
  return OpenStatus::kOk;
}

// Classic BPF on the rx socket, two parts:
//  1. own echoes: drop datagrams whose source port and address are our tx socket's. On a UDP socket the
//     filter runs with the packet data starting at the UDP header (offset 0: source port) and the IP header
//     reachable at SKF_NET_OFF (IPv4 source at +12, IPv6 source at +8..+23).
//  2. with rx ids (and config.kernel_id_filter): drop standard, non-error data frames whose id is not listed,
//     read at the fixed offsets python-can's (and our) msgpack encoding gives them (udp_wire.hpp: fixmap 11,
//     "timestamp" float64, "arbitration_id" fixint / uint8 / uint16, "is_extended_id", "is_remote_frame",
//     "is_error_frame"). Only a datagram whose layout is recognised and at least kIdFilterMinBytes long is
//     dropped; anything else (another encoder's key order, junk, an extended or error frame, a short
//     datagram) goes on to receive(), whose decoder and user-space filter stay the authority (and count
//     rx_rejected / rx_wrong_id_format as before). Such a frame costs no receive() and no system call.
// BPF loads convert from network byte order, so the constants are in host order. Out-of-range loads would
// drop the datagram (cBPF returns 0), hence the length check before any payload load.
bool UdpMulticastBus::attach_echo_filter(bool id_filter) {
  constexpr std::uint32_t kAccept = 0xFFFFFFFFU;  // keep the whole datagram
  constexpr std::uint32_t kDrop = 0;
  constexpr std::int32_t kV4Source = 12;
  constexpr std::int32_t kV6Source = 8;
  constexpr std::size_t kV6Words = 4;
  // The msgpack layout, as offsets from the UDP header (8 bytes) (udp_wire.cpp encode()).
  constexpr std::uint32_t kP = 8;                                  // UDP payload
  constexpr std::uint32_t kMapOff = kP + 0;                        // 0x8b: fixmap of 11
  constexpr std::uint32_t kTsKeyOff = kP + 1;                      // 0xa9 "timestamp"
  constexpr std::uint32_t kTsValOff = kP + 11;                     // 0xcb float64
  constexpr std::uint32_t kIdKeyOff = kP + 20;                     // 0xae "arbitration_id"
  constexpr std::uint32_t kIdValOff = kP + 35;                     // fixint | 0xcc u8 | 0xcd u16 (X = its length)
  constexpr std::uint32_t kExtKeyOff = kIdValOff;                  // + X: 0xae "is_extended_id"
  constexpr std::uint32_t kExtValOff = kExtKeyOff + 15;            // + X: 0xc2 false
  constexpr std::uint32_t kRtrKeyOff = kExtKeyOff + 16;            // + X: 0xaf "is_remote_frame"
  constexpr std::uint32_t kErrKeyOff = kExtKeyOff + 33;            // + X: 0xae "is_error_frame"
  constexpr std::uint32_t kErrValOff = kExtKeyOff + 48;            // + X: 0xc2 false
  constexpr std::uint32_t kIdFilterMinBytes = kErrValOff + 3 + 1;  // X <= 3
  constexpr std::size_t kMaxInsns = 2 + 2 * kV6Words + 2 + 48 + kUdpMaxFilterIds;
  std::array<sock_filter, kMaxInsns> code{};
  std::size_t n = 0;
  const auto stmt = [&](std::uint16_t op, std::uint32_t k) { code[n++] = sock_filter{op, 0, 0, k}; };
  const auto load_net_word = [&](std::int32_t off) {
    stmt(BPF_LD | BPF_W | BPF_ABS, static_cast<std::uint32_t>(SKF_NET_OFF + off));
  };
  // Forward jumps to labels whose index is known only at the end: accept, drop, and a few local ones.
  enum Label : std::uint8_t { kLAccept = 0, kLDrop, kLIdPart, kLNotFix, kLNotU8, kLExt, kLabels };
  std::array<std::size_t, kLabels> at{};
  struct Jump {
    std::size_t insn;
    Label target;
    bool on_true;
  };
  std::array<Jump, kMaxInsns> jumps{};
  std::size_t n_jumps = 0;
  const auto jump_if = [&](std::uint16_t op, std::uint32_t k, Label target, bool on_true) {
    jumps[n_jumps++] = Jump{n, target, on_true};
    code[n++] = sock_filter{static_cast<std::uint16_t>(BPF_JMP | op | BPF_K), 0, 0, k};
  };
  const auto jne = [&](std::uint32_t k, Label target) { jump_if(BPF_JEQ, k, target, false); };
  const auto jeq = [&](std::uint32_t k, Label target) { jump_if(BPF_JEQ, k, target, true); };
  const auto jump = [&](Label target) {
    jumps[n_jumps++] = Jump{n, target, true};
    code[n++] = sock_filter{BPF_JMP | BPF_JA, 0, 0, 0};
  };
  const auto ldb = [&](std::uint32_t off) { stmt(BPF_LD | BPF_B | BPF_ABS, off); };
  const auto ldb_x = [&](std::uint32_t off) { stmt(BPF_LD | BPF_B | BPF_IND, off); };

  // 1. Own echoes: not ours -> the id part.
  const Label not_ours = id_filter ? kLIdPart : kLAccept;
  stmt(BPF_LD | BPF_H | BPF_ABS, 0);  // UDP source port
  if (family_ == AF_INET6) {
    jne(ntohs(tx_local_.v6.sin6_port), not_ours);
    for (std::size_t w = 0; w < kV6Words; ++w) {
      std::uint32_t word = 0;
      std::memcpy(&word, &tx_local_.v6.sin6_addr.s6_addr[4 * w], sizeof word);
      load_net_word(kV6Source + static_cast<std::int32_t>(4 * w));
      jne(ntohl(word), not_ours);
    }
  } else {
    jne(ntohs(tx_local_.v4.sin_port), not_ours);
    load_net_word(kV4Source);
    jne(ntohl(tx_local_.v4.sin_addr.s_addr), not_ours);
  }
  jump(kLDrop);
  // 2. The id of a standard data frame.
  // NOLINTBEGIN(misc-redundant-expression): BPF_W and BPF_IMM are both 0, named as the BPF docs write them
  if (id_filter) {
    at[kLIdPart] = n;
    stmt(BPF_LD | BPF_W | BPF_LEN, 0);
    jump_if(BPF_JGE, kIdFilterMinBytes, kLAccept, false);  // shorter: receive() decides
    ldb(kMapOff);
    jne(0x8B, kLAccept);
    ldb(kTsKeyOff);
    jne(0xA9, kLAccept);
    ldb(kTsValOff);
    jne(0xCB, kLAccept);
    ldb(kIdKeyOff);
    jne(0xAE, kLAccept);
    ldb(kIdValOff);
    jump_if(BPF_JGE, 0x80, kLNotFix, true);
    stmt(BPF_ST, 0);  // M[0] = id (positive fixint)
    stmt(BPF_LDX | BPF_W | BPF_IMM, 1);
    jump(kLExt);
    at[kLNotFix] = n;
    jne(0xCC, kLNotU8);
    ldb(kIdValOff + 1);
    stmt(BPF_ST, 0);
    stmt(BPF_LDX | BPF_W | BPF_IMM, 2);
    jump(kLExt);
    at[kLNotU8] = n;
    jne(0xCD, kLAccept);  // uint32: an extended id, receive() counts it
    stmt(BPF_LD | BPF_H | BPF_ABS, kIdValOff + 1);
    stmt(BPF_ST, 0);
    stmt(BPF_LDX | BPF_W | BPF_IMM, 3);
    at[kLExt] = n;
    ldb_x(kExtKeyOff);
    jne(0xAE, kLAccept);
    ldb_x(kExtValOff);
    jne(0xC2, kLAccept);  // extended: receive() (rx_wrong_id_format)
    ldb_x(kRtrKeyOff);
    jne(0xAF, kLAccept);
    ldb_x(kErrKeyOff);
    jne(0xAE, kLAccept);
    ldb_x(kErrValOff);
    jne(0xC2, kLAccept);  // error frames are always delivered
    stmt(BPF_LD | BPF_MEM, 0);
    for (std::size_t i = 0; i < filter_count_; ++i) jeq(filter_[i], kLAccept);
    jump(kLDrop);
  }
  // NOLINTEND(misc-redundant-expression)
  at[kLDrop] = n;
  stmt(BPF_RET | BPF_K, kDrop);
  at[kLAccept] = n;
  stmt(BPF_RET | BPF_K, kAccept);
  for (std::size_t j = 0; j < n_jumps; ++j) {
    const Jump& jp = jumps[j];
    const std::size_t off = at[jp.target] - jp.insn - 1;
    if ((code[jp.insn].code & BPF_OP(0xFF)) == BPF_JA) {
      code[jp.insn].k = static_cast<std::uint32_t>(off);
    } else if (jp.on_true) {
      code[jp.insn].jt = static_cast<std::uint8_t>(off);
    } else {
      code[jp.insn].jf = static_cast<std::uint8_t>(off);
    }
  }
  sock_fprog prog{};
  prog.len = static_cast<unsigned short>(n);
  prog.filter = code.data();
  return setsockopt(rx_fd_, SOL_SOCKET, SO_ATTACH_FILTER, &prog, sizeof prog) == 0;
}

void UdpMulticastBus::close() {
  if (rx_fd_ >= 0) ::close(rx_fd_);
  if (tx_fd_ >= 0) ::close(tx_fd_);
  rx_fd_ = -1;
  tx_fd_ = -1;
  tx_local_ = SockAddr{};
  kernel_echo_filter_ = false;
  kernel_id_filter_ = false;
  blocking_wait_ = false;
  rx_next_ = 0;
  rx_count_ = 0;
}

std::uint16_t UdpMulticastBus::tx_port() const {
  return ntohs(family_ == AF_INET6 ? tx_local_.v6.sin6_port : tx_local_.v4.sin_port);
}

bool UdpMulticastBus::accepted(std::uint32_t id, bool extended) const {
  if (filter_count_ == 0) return true;
  if (extended) return false;
  for (std::size_t i = 0; i < filter_count_; ++i) {
    if (filter_[i] == id) return true;
  }
  return false;
}

bool UdpMulticastBus::is_own(const SockAddr& from) const {
  if (family_ == AF_INET6) {
    return from.v6.sin6_port == tx_local_.v6.sin6_port &&
           std::memcmp(&from.v6.sin6_addr, &tx_local_.v6.sin6_addr, sizeof(in6_addr)) == 0;
  }
  return from.v4.sin_addr.s_addr == tx_local_.v4.sin_addr.s_addr && from.v4.sin_port == tx_local_.v4.sin_port;
}

SendResult UdpMulticastBus::send(const CanFrame& frame) {
  if (tx_fd_ < 0) {
    ++counters_.tx_error;
    return SendResult::kError;
  }
  std::array<std::uint8_t, kTxSlotBytes>& buf = tx_slots_[0];
  const std::size_t n = udp_wire::encode(frame, realtime_s(), buf.data(), buf.size());
  if (n == 0) {
    ++counters_.tx_error;
    return SendResult::kError;
  }
  const ssize_t sent = ::send(tx_fd_, buf.data(), n, MSG_DONTWAIT | MSG_NOSIGNAL);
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

SendResult UdpMulticastBus::send_batch(std::span<const CanFrame> frames, std::size_t& sent) {
  sent = 0;
  if (frames.empty()) return SendResult::kOk;
  if (tx_fd_ < 0) {
    ++counters_.tx_error;
    return SendResult::kError;
  }
  const double stamp_s = realtime_s();  // python-can receivers replace it by their receive time
  while (sent < frames.size()) {
    // Encode up to kTxBatch frames; an invalid one ends the batch before it.
    std::size_t n = 0;
    bool invalid = false;
    while (n < kTxBatch && sent + n < frames.size()) {
      const std::size_t len = udp_wire::encode(frames[sent + n], stamp_s, tx_slots_[n].data(), tx_slots_[n].size());
      if (len == 0) {
        invalid = true;
        break;
      }
      tx_iov_[n] = iovec{tx_slots_[n].data(), len};
      ++n;
    }
    if (n > 0) {
      const int m = sendmmsg(tx_fd_, tx_msgs_.data(), static_cast<unsigned>(n), MSG_DONTWAIT | MSG_NOSIGNAL);
      if (m < 0) {
        const SendResult r = socket_util::map_send_errno(errno);
        if (r == SendResult::kWouldBlock) {
          ++counters_.tx_would_block;
        } else {
          ++counters_.tx_error;
        }
        return r;
      }
      counters_.tx_ok += static_cast<std::uint64_t>(m);
      sent += static_cast<std::size_t>(m);
      // Fewer than n went out: the kernel drops the error of the first one not sent; the next round
      // starts with it and reports it.
      if (static_cast<std::size_t>(m) < n) continue;
    }
    if (invalid) {
      ++counters_.tx_error;
      return SendResult::kError;
    }
  }
  return SendResult::kOk;
}

int UdpMulticastBus::fetch(int flags) {
  for (std::size_t i = 0; i < kRxBatch; ++i) {
    msghdr& h = rx_msgs_[i].msg_hdr;
    h.msg_namelen = sizeof(SockAddr);
    h.msg_controllen = sizeof(Control::bytes);
    h.msg_flags = 0;
    rx_msgs_[i].msg_len = 0;
  }
  return recvmmsg(rx_fd_, rx_msgs_.data(), static_cast<unsigned>(kRxBatch), flags, nullptr);
}

ReceiveResult UdpMulticastBus::take_fetched(CanFrame& out) {
  while (rx_next_ < rx_count_) {
    const std::size_t i = rx_next_++;
    const msghdr& h = rx_msgs_[i].msg_hdr;
    if (is_own(rx_from_[i])) {
      ++echoes_dropped_;  // our own datagram, looped back (no kernel filter)
      continue;
    }
    if ((h.msg_flags & MSG_TRUNC) != 0) {
      ++counters_.rx_rejected;
      return ReceiveResult::kRejected;
    }
    CanFrame f;
    if (udp_wire::decode(rx_slots_[i].data(), rx_msgs_[i].msg_len, f) != udp_wire::WireStatus::kOk) {
      ++counters_.rx_rejected;
      return ReceiveResult::kRejected;
    }
    if (!f.error && !accepted(f.id, f.extended)) {
      if (f.extended && accepted(f.id, false)) ++counters_.rx_wrong_id_format;  // e.g. an extended "EStop"
      ++filtered_;
      continue;
    }
    f.timestamp_ns = socket_util::timestamp_ns_from_cmsg(h);
    if (f.error) ++counters_.error_frames;
    ++counters_.rx_ok;
    out = f;
    return ReceiveResult::kOk;
  }
  return ReceiveResult::kTimeout;
}

ReceiveResult UdpMulticastBus::receive(CanFrame& out, std::int64_t timeout_ns) {
  if (rx_fd_ < 0) return ReceiveResult::kError;
  const std::int64_t deadline = timeout_ns > 0 ? socket_util::monotonic_now_ns() + timeout_ns : 0;
  for (;;) {
    const ReceiveResult taken = take_fetched(out);
    if (taken != ReceiveResult::kTimeout) return taken;
    const std::int64_t left = timeout_ns > 0 ? deadline - socket_util::monotonic_now_ns() : 0;
    // Long waits block in recvmmsg() (one system call: returns with the first datagram, plus whatever else
    // is queued by then); short ones and polls are non-blocking, with ppoll() for a short remainder.
    const bool block = blocking_wait_ && left >= kRxWaitSlice_ns;
    const int n = fetch(block ? MSG_WAITFORONE : MSG_DONTWAIT);
    if (n > 0) {
      rx_next_ = 0;
      rx_count_ = static_cast<std::size_t>(n);
      continue;
    }
    const int err = errno;
    if (n < 0 && err == EINTR) return ReceiveResult::kTimeout;  // a signal: let the caller look at it
    if (n < 0) {
      const ReceiveResult r = socket_util::map_receive_errno(err);
      if (r != ReceiveResult::kTimeout) return r;
    }
    if (block) continue;  // a whole slice passed: the deadline decides
    if (left <= 0 || !socket_util::wait_readable(rx_fd_, left)) return ReceiveResult::kTimeout;
  }
}

}  // namespace wmr::hal
