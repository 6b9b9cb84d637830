// UdpMulticastBus: CAN over UDP multicast, wire-compatible with python-can 4.1's "udp_multicast"
// interface (one msgpack map per datagram, see udp_wire.hpp). IPv4 or IPv6 groups (bus strings in
// bus_factory.hpp / README.md): python-can's DEFAULT_GROUP_IPv4 239.74.163.2 (our default) and its
// DEFAULT_GROUP_IPv6 ff15:7079:7468:6f6e:6465:6d6f:6d63:6173 (python-can's default channel), port 43113,
// TTL / hop limit 1.
//
// Sockets (python-can binds one socket to ("", port) with SO_REUSEADDR, joins the group, sends from the
// same socket, keeps multicast loop on and so receives its own datagrams back):
//  - rx: SO_REUSEADDR (same as python-can, so both can bind the port in one network namespace), bound to
//    GROUP:PORT, joined (IP_ADD_MEMBERSHIP on INADDR_ANY / IPV6_JOIN_GROUP on interface 0, as python-can),
//    IP(V6)_MULTICAST_ALL off, SO_TIMESTAMPNS, SO_RCVTIMEO (kRxWaitSlice_ns: receive() waits in the kernel);
//  - tx: a separate socket on an ephemeral port, connect()ed to GROUP:PORT, TTL / hop limit, and multicast
//    loop on (other processes on this host, python-can among them, must see our frames).
// Our own echoes (looped back to our rx socket) are recognised by their source address and port, the tx
// socket's (getsockname after connect): a classic BPF socket filter on the rx socket drops them in the
// kernel (a UDP socket's filter sees the UDP header at offset 0 and the IP header at SKF_NET_OFF), so they
// cost no system call; where the filter cannot be attached (kernel_echo_filter() false, e.g. an emulator)
// receive() drops them and counts them in echoes_dropped(), not in rx_rejected.
// Batching: receive() fetches up to kRxBatch datagrams per recvmmsg() and hands them out one by one;
// send_batch() sends up to kTxBatch frames per sendmmsg(). Datagrams over kRxSlotBytes are rejected
// (truncated; python-can's classic frames are < 200 bytes, ours 164 at most).
// Receive timestamps: SO_TIMESTAMPNS, CLOCK_REALTIME ns. Malformed, FD or inconsistent datagrams are
// counted in rx_rejected and receive() returns kRejected; nothing crashes on any input.
// Optional id filter (python-can filters in user space): frames whose id is not listed are dropped
// silently: in the kernel by the same socket filter where it recognises python-can's layout (a standard,
// non-error data frame; kernel_id_filter()), else in receive() (counted in filtered()).
// No heap: buffers are members; no exceptions.
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "hal/can/can_bus.hpp"
#include "hal/can/open_status.hpp"
#include "hal/can/socket_util.hpp"
#include "hal/can/udp_wire.hpp"

namespace wmr::hal {

inline constexpr std::string_view kUdpDefaultGroup = "239.74.163.2";  // python-can DEFAULT_GROUP_IPv4
inline constexpr std::string_view kUdpDefaultGroupV6 = "ff15:7079:7468:6f6e:6465:6d6f:6d63:6173";  // DEFAULT_GROUP_IPv6
inline constexpr std::uint16_t kUdpDefaultPort = 43113;
inline constexpr std::uint8_t kUdpDefaultTtl = 1;
inline constexpr std::size_t kUdpMaxFilterIds = 32;

inline constexpr std::size_t kRxBatch = 8;                   // datagrams per recvmmsg()
inline constexpr std::size_t kRxSlotBytes = 512;             // per received datagram (larger ones: kRejected)
inline constexpr std::size_t kTxBatch = 8;                   // frames per sendmmsg()
inline constexpr std::size_t kTxSlotBytes = 192;             // per sent datagram (udp_wire::encode needs 164 at most)
inline constexpr std::int64_t kRxWaitSlice_ns = 50'000'000;  // longest single kernel wait of receive()

struct UdpMulticastConfig {
  sa_family_t family = AF_INET;  // AF_INET (group) or AF_INET6 (group6)
  in_addr group{};               // network byte order, must be in 224.0.0.0/4
  in6_addr group6{};             // must be in ff00::/8
  std::uint16_t port = kUdpDefaultPort;
  std::uint8_t ttl = kUdpDefaultTtl;        // IPv4 TTL / IPv6 hop limit
  std::span<const std::uint32_t> rx_ids{};  // standard ids to accept; empty = all
  int rcvbuf_bytes = 1 << 20;               // requested SO_RCVBUF (the kernel may cap it)
  bool kernel_echo_filter = true;           // drop our own echoes with a socket filter (false: in user space)
  // With rx_ids: the same filter also drops standard data frames with other ids whose python-can layout
  // it recognises (false, or without the echo filter: only the user-space filter, counted in filtered()).
  bool kernel_id_filter = true;
};

// Parses the channel (the part after "udp:" / "udp_multicast:"):
//   ""                    the defaults, 239.74.163.2:43113
//   IPV4 | IPV4:PORT      e.g. 239.74.163.2, 239.74.163.2:43114
//   IPV6                  e.g. ff15:7079:7468:6f6e:6465:6d6f:6d63:6173 (port 43113)
//   [IPV6] | [IPV6]:PORT  e.g. [ff15::1]:43114
// kBadAddress if the group is not an IPv4 (224.0.0.0/4) or IPv6 (ff00::/8) multicast address or the port
// is not 1..65535.
[[nodiscard]] OpenStatus parse_udp_channel(std::string_view channel, UdpMulticastConfig& out);

class UdpMulticastBus final : public CanBus {
 public:
  UdpMulticastBus() = default;
  ~UdpMulticastBus() { close(); }  // not virtual: CanBus is never deleted through a base pointer

  [[nodiscard]] OpenStatus open(const UdpMulticastConfig& config);
  void close();
  [[nodiscard]] bool is_open() const { return rx_fd_ >= 0; }

  [[nodiscard]] SendResult send(const CanFrame& frame) override;
  [[nodiscard]] SendResult send_batch(std::span<const CanFrame> frames, std::size_t& sent) override;
  [[nodiscard]] ReceiveResult receive(CanFrame& out, std::int64_t timeout_ns) override;
  [[nodiscard]] BusState state() const override { return BusState::kActive; }
  [[nodiscard]] const BusCounters& counters() const override { return counters_; }
  void note_dropped() override { ++counters_.tx_dropped; }

  // Own echoes dropped in user space (0 while the kernel filter works).
  [[nodiscard]] std::uint64_t echoes_dropped() const { return echoes_dropped_; }
  // Whether the kernel drops our own echoes (socket filter attached).
  [[nodiscard]] bool kernel_echo_filter() const { return kernel_echo_filter_; }
  // Whether the kernel also drops frames with ids not in rx_ids (those are then not counted in filtered()).
  [[nodiscard]] bool kernel_id_filter() const { return kernel_id_filter_; }
  // Frames dropped by the user-space id filter (the ones the kernel filter did not recognise).
  [[nodiscard]] std::uint64_t filtered() const { return filtered_; }
  // Whether the kernel stamps received frames (SO_TIMESTAMPNS); without it timestamp_ns is 0 (qemu-user).
  [[nodiscard]] bool kernel_timestamps() const { return kernel_timestamps_; }
  // The tx socket's local port (our datagrams' source port), 0 if closed.
  [[nodiscard]] std::uint16_t tx_port() const;
  [[nodiscard]] sa_family_t family() const { return family_; }

 private:
  union SockAddr {
    sockaddr sa;
    sockaddr_in v4;
    sockaddr_in6 v6;
  };
  [[nodiscard]] bool accepted(std::uint32_t id, bool extended) const;
  [[nodiscard]] bool is_own(const SockAddr& from) const;
  [[nodiscard]] bool attach_echo_filter(bool id_filter);
  // One recvmmsg() into the rx slots; flags MSG_DONTWAIT (poll) or MSG_WAITFORONE (blocking wait of at
  // most kRxWaitSlice_ns). Returns the datagram count, or -1 with errno.
  int fetch(int flags);
  // The next fetched datagram: kOk / kRejected, or kTimeout when none is left (echoes, filtered ids skipped).
  ReceiveResult take_fetched(CanFrame& out);

  int rx_fd_ = -1;
  int tx_fd_ = -1;
  sa_family_t family_ = AF_INET;
  SockAddr tx_local_{};
  bool kernel_echo_filter_ = false;
  bool kernel_id_filter_ = false;
  bool blocking_wait_ = false;  // rx socket is blocking with SO_RCVTIMEO = kRxWaitSlice_ns
  std::array<std::uint32_t, kUdpMaxFilterIds> filter_{};
  std::size_t filter_count_ = 0;
  BusCounters counters_{};
  std::uint64_t echoes_dropped_ = 0;
  std::uint64_t filtered_ = 0;
  bool kernel_timestamps_ = false;
  // Receive batch: rx_next_ .. rx_count_ - 1 are fetched and not yet handed out.
  std::size_t rx_next_ = 0;
  std::size_t rx_count_ = 0;
  std::array<mmsghdr, kRxBatch> rx_msgs_{};
  std::array<iovec, kRxBatch> rx_iov_{};
  std::array<SockAddr, kRxBatch> rx_from_{};
  struct alignas(cmsghdr) Control {
    std::uint8_t bytes[socket_util::kTimestampCmsgSpace];
  };
  std::array<Control, kRxBatch> rx_control_{};
  std::array<std::array<std::uint8_t, kRxSlotBytes>, kRxBatch> rx_slots_{};
  // Send batch.
  std::array<mmsghdr, kTxBatch> tx_msgs_{};
  std::array<iovec, kTxBatch> tx_iov_{};
  std::array<std::array<std::uint8_t, kTxSlotBytes>, kTxBatch> tx_slots_{};
};

}  // namespace wmr::hal
