// vcan smoke test: the guest (or host) really has SocketCAN. Two raw CAN sockets on one vcan
// interface: frames written on one arrive on the other, complete and in order; a kernel filter keeps
// only the frames it matches; a frame on a second interface does not leak onto the first.
// Plain POSIX + <linux/can.h>, no GoogleTest: it is linked statically to run in the busybox guest.
// Usage: wmr_vcan_smoke [IFACE [OTHER_IFACE]]   (default vcan0 vcan1; OTHER_IFACE "-" skips that case)
//        wmr_vcan_smoke echo IFACE COUNT READY_FILE   answer COUNT frames in lockstep; READY_FILE is
//                                                     created once the socket is bound
//        wmr_vcan_smoke ping IFACE COUNT              send COUNT frames, each after the previous answer
//   (the two-process form, for tests/vcan/two_process.sh: one process per end of the bus)
// Exit status: 0 all checks passed, 1 a check failed (each failure is printed).
#include <fcntl.h>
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
#include <cstdlib>
#include <cstring>

namespace {

constexpr int kRecvTimeout_ms = 1000;  // generous: only a missing frame may hit it, no timing is asserted
constexpr int kSilence_ms = 100;       // how long "nothing more arrives" is watched
constexpr int kOrderedFrames = 200;    // below the default socket queues, so no drop is legitimate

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
    const canid_t id =
        extended ? (CAN_EFF_FLAG | (0x1ABC000U + static_cast<canid_t>(i))) : (0x100U + static_cast<canid_t>(i % 0x700));
    const can_frame sent = make_frame(id, static_cast<std::uint8_t>(i % 9), static_cast<std::uint8_t>(i));
    if (!send_frame(tx, sent)) break;
    can_frame got{};
    if (!recv_frame(rx, got, kRecvTimeout_ms)) {
      std::printf("frame %d: nothing received\n", i);
      break;
    }
    if (!same_frame(sent, got)) {
      std::printf("frame %d: sent id 0x%X len %u, got id 0x%X len %u\n", i, sent.can_id, sent.len, got.can_id, got.len);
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
  for (int i = 0; i < kBurst; ++i)
    send_frame(tx, make_frame(0x200U + static_cast<canid_t>(i), 8, static_cast<std::uint8_t>(i)));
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

// The two-process form is a lockstep exchange, the pattern of firmware and emulator: "ping" sends
// frame i and waits for its answer before frame i+1; "echo" answers each frame with the same payload
// on id + kAnswerOffset. Unpaced streaming would be the wrong test: a receiver that falls behind loses
// frames when its socket queue overflows (a real SocketCAN behaviour, seen with 2000 unpaced frames).
constexpr canid_t kPingBaseId = 0x400U;
constexpr canid_t kAnswerOffset = 0x100U;

can_frame ping_frame(int i) {
  can_frame f = make_frame(kPingBaseId + static_cast<canid_t>(i % 0x100), 8, static_cast<std::uint8_t>(i));
  f.data[0] = static_cast<std::uint8_t>(i & 0xFF);
  f.data[1] = static_cast<std::uint8_t>((i >> 8) & 0xFF);
  return f;
}

int run_ping(const char* iface, int count) {
  const int fd = open_raw(iface);
  if (fd < 0) return 1;
  int answered = 0;
  for (int i = 0; i < count; ++i) {
    const can_frame sent = ping_frame(i);
    if (!send_frame(fd, sent)) break;
    can_frame got{};
    if (!recv_frame(fd, got, 5 * kRecvTimeout_ms)) {
      std::printf("ping: frame %d: no answer\n", i);
      break;
    }
    can_frame expected = sent;
    expected.can_id = sent.can_id + kAnswerOffset;
    if (!same_frame(got, expected)) {
      std::printf("ping: frame %d: answer id 0x%X data[0..1] %u %u, expected id 0x%X\n", i, got.can_id, got.data[0],
                  got.data[1], expected.can_id);
      break;
    }
    ++answered;
  }
  std::printf("ping: %d of %d frames answered in order on %s\n", answered, count, iface);
  ::close(fd);
  return answered == count ? 0 : 1;
}

int run_echo(const char* iface, int count, const char* ready_file) {
  const int fd = open_raw(iface);
  if (fd < 0) return 1;
  const int ready = ::open(ready_file, O_CREAT | O_WRONLY | O_TRUNC, 0644);
  if (ready < 0) {
    std::printf("echo: cannot create %s: %s\n", ready_file, std::strerror(errno));
    return 1;
  }
  ::close(ready);
  int echoed = 0;
  for (int i = 0; i < count; ++i) {
    can_frame got{};
    if (!recv_frame(fd, got, 5 * kRecvTimeout_ms)) {
      std::printf("echo: frame %d: nothing received\n", i);
      break;
    }
    if (!same_frame(got, ping_frame(i))) {
      std::printf("echo: frame %d: got id 0x%X data[0..1] %u %u\n", i, got.can_id, got.data[0], got.data[1]);
      break;
    }
    got.can_id += kAnswerOffset;
    if (!send_frame(fd, got)) break;
    ++echoed;
  }
  can_frame extra{};
  const bool silent = !recv_frame(fd, extra, kSilence_ms);
  std::printf("echo: %d of %d frames in order on %s%s\n", echoed, count, iface, silent ? "" : ", then an extra frame");
  ::close(fd);
  return echoed == count && silent ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "ping") == 0) return run_ping(argv[2], std::atoi(argv[3]));
  if (argc == 5 && std::strcmp(argv[1], "echo") == 0) return run_echo(argv[2], std::atoi(argv[3]), argv[4]);
  const char* iface = argc > 1 ? argv[1] : "vcan0";
  const char* other = argc > 2 ? argv[2] : "vcan1";
  std::printf("vcan smoke on %s (other: %s)\n", iface, other);
  frames_arrive_in_order(iface);
  kernel_filter_passes_only_matches(iface);
  if (std::strcmp(other, "-") == 0) {
  } else if (::if_nametoindex(other) == 0 && std::getenv("WMR_VCAN_GUEST") == nullptr) {
    // A developer host may have set up vcan0 only; the guest always has both, so there it is a failure.
    std::printf("%s absent on this host: interface separation not checked\n", other);
  } else {
    other_interface_does_not_leak(iface, other);
  }
  std::printf("%s: %d failure(s)\n", g_failures == 0 ? "PASS" : "FAILED", g_failures);
  return g_failures == 0 ? 0 : 1;
}
