// Small helpers shared by the socket backends (UDP, SocketCAN). Kernel-free and unit-tested.
#pragma once

#include <sys/socket.h>

#include <cstdint>

#include "hal/can/can_bus.hpp"

namespace wmr::hal::socket_util {

// Control-message space for one SCM_TIMESTAMPNS (struct timespec).
inline constexpr std::size_t kTimestampCmsgSpace = CMSG_SPACE(sizeof(struct timespec));

// Control-message space for one SO_RXQ_OVFL drop counter (uint32).
inline constexpr std::size_t kDropCounterCmsgSpace = CMSG_SPACE(sizeof(std::uint32_t));

// The SO_RXQ_OVFL counter (frames dropped at this socket since it was opened) carried by msg, if any.
[[nodiscard]] bool drop_counter_from_cmsg(const msghdr& msg, std::uint32_t& drops);

// The SO_TIMESTAMPNS kernel receive time (CLOCK_REALTIME, ns) carried by msg, or 0 if there is none.
[[nodiscard]] std::int64_t timestamp_ns_from_cmsg(const msghdr& msg);

// errno of a failed non-blocking send: back-pressure (ENOBUFS, EAGAIN/EWOULDBLOCK) or an error.
[[nodiscard]] SendResult map_send_errno(int err);
// errno of a failed non-blocking receive: nothing there yet (EAGAIN/EWOULDBLOCK, EINTR) or an error.
[[nodiscard]] ReceiveResult map_receive_errno(int err);

// Monotonic now, for receive() timeouts.
[[nodiscard]] std::int64_t monotonic_now_ns();
// Wait until fd is readable or timeout_ns passes (ppoll). True if readable (or an error is pending).
[[nodiscard]] bool wait_readable(int fd, std::int64_t timeout_ns);

}  // namespace wmr::hal::socket_util
