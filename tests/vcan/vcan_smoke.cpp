// vcan smoke test: the guest (or host) really has SocketCAN. Two raw CAN sockets on one vcan
// interface: frames written on one arrive on the other, complete and in order; a kernel filter keeps
// only the frames it matches; a frame on a second interface does not leak onto the first.
// Plain POSIX + <linux/can.h>, no GoogleTest: it is linked statically to run in the busybox guest.
// Usage: wmr_vcan_smoke [IFACE [OTHER_IFACE]]   (default vcan0 vcan1; OTHER_IFACE "-" skips that case)
// Exit status: 0 all checks passed, 1 a check failed (each failure is printed).
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>

namespace {

constexpr int kRecvTimeout_ms = 1000;   // generous: only a missing frame may hit it, no timing is asserted
constexpr int kSilence_ms = 100;        // how long "nothing more arrives" is watched
constexpr int kOrderedFrames = 200;     // below the default socket queues, so no drop is legitimate

int g_failures = 0;

void check(bool ok, const char* what) {
  if (!ok) {
    ++g_failures;
    std::printf("FAIL: %s\n", what);
  }
}

// A raw CAN socket bound to one interface; -1 (and a printed reason) if that is impossible.
int open_raw(const char* iface) {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) {
    std::printf("socket(PF_CAN, SOCK_RAW, CAN_RAW): %s\n", std::strerror(errno));
    return -1;
  }
  const unsigned index = ::if_nametoindex(iface);
  if (index == 0) {
    std::printf("if_nametoindex(%s): %s\n", iface, std::strerror(errno));
    ::close(fd);
    return -1;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    std::printf("bind(%s): %s\n", iface, std::strerror(errno));
    ::close(fd);
    return -1;
  }
  return fd;
}

bool send_frame(int fd, const can_frame& f) {
  const ssize_t n = ::write(fd, &f, sizeof f);
  if (n != static_cast<ssize_t>(sizeof f)) {
    std::printf("write: %zd (%s)\n", n, n < 0 ? std::strerror(errno) : "short");
    return false;
  }
  return true;
}

// Waits up to timeout_ms for one frame; false on timeout or error.
bool recv_frame(int fd, can_frame& f, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, timeout_ms) != 1) return false;
  const ssize_t n = ::read(fd, &f, sizeof f);
  return n == static_cast<ssize_t>(sizeof f);
}

can_frame make_frame(canid_t id, std::uint8_t len, std::uint8_t seed) {
  can_frame f{};
  f.can_id = id;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(seed + i * 17U);
  return f;
}

bool same_frame(const can_frame& a, const can_frame& b) {
  return a.can_id == b.can_id && a.len == b.len && std::memcmp(a.data, b.data, a.len) == 0;
}

// Case 1: many frames (standard and extended ids, every length 0..8) arrive complete and in order,
// and the sender does not get its own frames back (CAN_RAW_RECV_OWN_MSGS is off by default).
void frames_arrive_in_order(const char* iface) {
  const int tx = open_raw(iface);
  const int rx = open_raw(iface);
  check(tx >= 0 && rx >= 0, "open two raw sockets");
  if (tx < 0 || rx < 0) return;
  int received = 0;
  for (int i = 0; i < kOrderedFrames; ++i) {
    const bool extended = (i % 3) == 0;
    const canid_t id = extended ? (CAN_EFF_FLAG | (0x1ABC000U + static_cast<canid_t>(i)))
                                : (0x100U + static_cast<canid_t>(i % 0x700));
    const can_frame sent = make_frame(id, static_cast<std::uint8_t>(i % 9), static_cast<std::uint8_t>(i));
    if (!send_frame(tx, sent)) break;
    can_frame got{};
    if (!recv_frame(rx, got, kRecvTimeout_ms)) {
      std::printf("frame %d: nothing received\n", i);
      break;
    }
    if (!same_frame(sent, got)) {
      std::printf("frame %d: sent id 0x%X len %u, got id 0x%X len %u\n", i, sent.can_id, sent.len,
                  got.can_id, got.len);
      break;
    }
    ++received;
  }
  check(received == kOrderedFrames, "every frame arrives, equal and in order");
  can_frame extra{};
  check(!recv_frame(rx, extra, kSilence_ms), "no frame beyond those sent");
  check(!recv_frame(tx, extra, kSilence_ms), "the sender does not receive its own frames");
  // Burst: write all first, then read all: order is kept through the receive queue too.
  constexpr int kBurst = 50;
  for (int i = 0; i < kBurst; ++i) send_frame(tx, make_frame(0x200U + static_cast<canid_t>(i), 8, static_cast<std::uint8_t>(i)));
  int in_order = 0;
  for (int i = 0; i < kBurst; ++i) {
    can_frame got{};
    if (!recv_frame(rx, got, kRecvTimeout_ms)) break;
    if (!same_frame(got, make_frame(0x200U + static_cast<canid_t>(i), 8, static_cast<std::uint8_t>(i)))) break;
    ++in_order;
  }
  check(in_order == kBurst, "a burst of frames is read back in the order written");
  std::printf("in order: %d single frames, %d burst frames\n", received, in_order);
  ::close(tx);
  ::close(rx);
}

// Case 2: a kernel filter on the receiver passes only the matching id.
void kernel_filter_passes_only_matches(const char* iface) {
  const int tx = open_raw(iface);
  const int rx = open_raw(iface);
  check(tx >= 0 && rx >= 0, "open two raw sockets for the filter case");
  if (tx < 0 || rx < 0) return;
  const can_filter filter{0x123U, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG};
  check(::setsockopt(rx, SOL_CAN_RAW, CAN_RAW_FILTER, &filter, sizeof filter) == 0, "set CAN_RAW_FILTER");
  const canid_t ids[] = {0x122U, 0x123U, 0x124U, CAN_EFF_FLAG | 0x123U, 0x123U};
  for (canid_t id : ids) send_frame(tx, make_frame(id, 2, 0x55));
  int matched = 0;
  can_frame got{};
  while (recv_frame(rx, got, kSilence_ms)) {
    check(got.can_id == 0x123U, "only id 0x123 (standard) passes the filter");
    ++matched;
  }
  check(matched == 2, "both 0x123 frames pass the filter");
  ::close(tx);
  ::close(rx);
}

// Case 3: interfaces are separate buses.
void other_interface_does_not_leak(const char* iface, const char* other) {
  const int rx = open_raw(iface);
  const int tx = open_raw(other);
  check(tx >= 0 && rx >= 0, "open sockets on both interfaces");
  if (tx < 0 || rx < 0) return;
  send_frame(tx, make_frame(0x321U, 1, 1));
  can_frame got{};
  check(!recv_frame(rx, got, kSilence_ms), "a frame on the other interface is not seen here");
  ::close(tx);
  ::close(rx);
}

}  // namespace

int main(int argc, char** argv) {
  const char* iface = argc > 1 ? argv[1] : "vcan0";
  const char* other = argc > 2 ? argv[2] : "vcan1";
  std::printf("vcan smoke on %s (other: %s)\n", iface, other);
  frames_arrive_in_order(iface);
  kernel_filter_passes_only_matches(iface);
  if (std::strcmp(other, "-") != 0) other_interface_does_not_leak(iface, other);
  std::printf("%s: %d failure(s)\n", g_failures == 0 ? "PASS" : "FAILED", g_failures);
  return g_failures == 0 ? 0 : 1;
}
