#include "hal/can/socketcan_bus.hpp"

#include <linux/can/raw.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "hal/can/socket_util.hpp"

namespace wmr::hal {

namespace {
bool set_int_option(int fd, int level, int name, int value) {
  return setsockopt(fd, level, name, &value, sizeof value) == 0;
}
}  // namespace

OpenStatus check_iface_name(std::string_view iface) {
  if (iface.empty() || iface.size() >= IFNAMSIZ) return OpenStatus::kBadAddress;
  for (char c : iface) {
    if (c == '/' || c == ':' || c == ' ' || c == '\t' || c == '\n' || c == '\0') return OpenStatus::kBadAddress;
  }
  return OpenStatus::kOk;
}

OpenStatus SocketCanBus::open(const SocketCanConfig& config) {
  if (is_open()) return OpenStatus::kAlreadyOpen;
  const OpenStatus name_ok = check_iface_name(config.iface);
  if (name_ok != OpenStatus::kOk) return name_ok;

  std::array<can_filter, socketcan::kMaxFilters> filters{};
  std::size_t n_filters = 0;
  if (!config.rx_ids.empty()) {
    n_filters = socketcan::make_filters(config.rx_ids, false, filters);
    if (n_filters == 0) return OpenStatus::kConfigError;
  }

  const auto fail = [this](OpenStatus s) {
    close();
    return s;
  };
  fd_ = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int e = errno;
    return fail(e == EAFNOSUPPORT || e == EPROTONOSUPPORT ? OpenStatus::kUnsupported : OpenStatus::kSocketError);
  }
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, config.iface.data(), config.iface.size());
  if (ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) return fail(OpenStatus::kNoSuchInterface);

  if (n_filters > 0 && setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                                  static_cast<socklen_t>(n_filters * sizeof(can_filter))) != 0) {
    return fail(OpenStatus::kConfigError);
  }
  const can_err_mask_t mask = config.error_mask;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) != 0) {
    return fail(OpenStatus::kConfigError);
  }
  if (!set_int_option(fd_, SOL_SOCKET, SO_TIMESTAMPNS, 1)) return fail(OpenStatus::kConfigError);
  if (config.sndbuf_bytes > 0 && !set_int_option(fd_, SOL_SOCKET, SO_SNDBUF, config.sndbuf_bytes)) {
    return fail(OpenStatus::kConfigError);
  }
  if (config.rcvbuf_bytes > 0 && !set_int_option(fd_, SOL_SOCKET, SO_RCVBUF, config.rcvbuf_bytes)) {
    return fail(OpenStatus::kConfigError);
  }
  (void)set_int_option(fd_, SOL_SOCKET, SO_RXQ_OVFL, 1);  // best effort: drop counter in each recvmsg
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return fail(errno == ENODEV ? OpenStatus::kNoSuchInterface : OpenStatus::kBindError);
  }
  deliver_error_frames_ = config.deliver_error_frames;
  kernel_drops_ = 0;
  state_ = BusState::kActive;
  return OpenStatus::kOk;
}

void SocketCanBus::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

SendResult SocketCanBus::send(const CanFrame& frame) {
  can_frame cf{};
  if (fd_ < 0 || frame.error || !socketcan::to_kernel(frame, cf)) {
    ++counters_.tx_error;
    return SendResult::kError;
  }
  const ssize_t n = ::send(fd_, &cf, sizeof cf, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof cf)) {
    ++counters_.tx_ok;
    return SendResult::kOk;
  }
  const SendResult r = n < 0 ? socket_util::map_send_errno(errno) : SendResult::kError;
  if (r == SendResult::kWouldBlock) {
    ++counters_.tx_would_block;
  } else {
    ++counters_.tx_error;
  }
  return r;
}

bool SocketCanBus::handle_kernel_frame(const can_frame& in, std::int64_t timestamp_ns, CanFrame& out, bool& rejected) {
  rejected = false;
  CanFrame f;
  if (!socketcan::from_kernel(in, f)) {
    ++counters_.rx_rejected;
    rejected = true;
    return false;
  }
  f.timestamp_ns = timestamp_ns;
  if (f.error) {
    ++counters_.error_frames;
    const BusState next = socketcan::next_state(in, state_);
    if (next == BusState::kBusOff && state_ != BusState::kBusOff) ++counters_.bus_off_events;
    state_ = next;
    if (!deliver_error_frames_) return false;
  } else {
    ++counters_.rx_ok;
  }
  out = f;
  return true;
}

ReceiveResult SocketCanBus::receive(CanFrame& out, std::int64_t timeout_ns) {
  if (fd_ < 0) return ReceiveResult::kError;
  const std::int64_t deadline = timeout_ns > 0 ? socket_util::monotonic_now_ns() + timeout_ns : 0;
  for (;;) {
    can_frame cf{};
    iovec iov{&cf, sizeof cf};
    alignas(cmsghdr) std::uint8_t control[socket_util::kTimestampCmsgSpace + socket_util::kDropCounterCmsgSpace] = {};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      const ReceiveResult r = socket_util::map_receive_errno(errno);
      if (r != ReceiveResult::kTimeout) return r;
      const std::int64_t left = timeout_ns > 0 ? deadline - socket_util::monotonic_now_ns() : 0;
      if (left <= 0 || !socket_util::wait_readable(fd_, left)) return ReceiveResult::kTimeout;
      continue;
    }
    if (n != static_cast<ssize_t>(sizeof cf) || (msg.msg_flags & MSG_TRUNC) != 0) {
      ++counters_.rx_rejected;
      return ReceiveResult::kRejected;
    }
    std::uint32_t drops = 0;
    if (socket_util::drop_counter_from_cmsg(msg, drops)) kernel_drops_ = drops;
    bool rejected = false;
    if (handle_kernel_frame(cf, socket_util::timestamp_ns_from_cmsg(msg), out, rejected)) {
      return ReceiveResult::kOk;
    }
    if (rejected) return ReceiveResult::kRejected;
    // a consumed error frame: keep waiting for a data frame
  }
}

}  // namespace wmr::hal
