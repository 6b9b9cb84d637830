#include "hal/can/socket_util.hpp"

#include <poll.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace wmr::hal::socket_util {

namespace {
constexpr std::int64_t kNsPerS = 1000000000;
}

std::int64_t timestamp_ns_from_cmsg(const msghdr& msg) {
  // CMSG_FIRSTHDR/CMSG_NXTHDR take a non-const msghdr*; they do not modify it.
  msghdr& m = const_cast<msghdr&>(msg);
  for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      if (ts.tv_nsec < 0 || ts.tv_nsec >= kNsPerS) return 0;
      return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
    }
  }
  return 0;
}

bool drop_counter_from_cmsg(const msghdr& msg, std::uint32_t& drops) {
  msghdr& m = const_cast<msghdr&>(msg);
  for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      return true;
    }
  }
  return false;
}

SendResult map_send_errno(int err) {
  if (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK || err == EINTR) return SendResult::kWouldBlock;
  return SendResult::kError;
}

ReceiveResult map_receive_errno(int err) {
  if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) return ReceiveResult::kTimeout;
  return ReceiveResult::kError;
}

std::int64_t monotonic_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
}

bool wait_readable(int fd, std::int64_t timeout_ns) {
  if (timeout_ns < 0) timeout_ns = 0;
  pollfd p{};
  p.fd = fd;
  p.events = POLLIN;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(timeout_ns % kNsPerS);
  const int n = ppoll(&p, 1, &ts, nullptr);
  return n > 0;
}

}  // namespace wmr::hal::socket_util
