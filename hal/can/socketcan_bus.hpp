// SocketCanBus: a raw PF_CAN socket ("socketcan:IFACE"), non-blocking, classic CAN.
//  - kernel receive filters (CAN_RAW_FILTER) for the ids given at open (exact match, data frames,
//    standard ids); none given = receive everything;
//  - error frames (CAN_RAW_ERR_FILTER, default all classes) drive the bus state: controller
//    warning/passive, bus-off (counted in bus_off_events), restarted; each one counts in error_frames.
//    They are consumed by receive() unless deliver_error_frames is set (then returned with error=true);
//  - kernel receive timestamps (SO_TIMESTAMPNS via recvmsg, CLOCK_REALTIME ns) in CanFrame::timestamp_ns;
//  - send() never blocks: ENOBUFS (queue full) / EAGAIN -> kWouldBlock, anything else kError. Note: vcan
//    never pushes back (it frees each frame at once), so there a flood shows up as drops at the
//    receivers instead: SO_RXQ_OVFL is enabled and kernel_drops() reports the kernel's count of frames
//    dropped because this socket's receive queue was full.
// Other sockets on the same host see our frames (CAN_RAW_LOOPBACK default on); we do not see our own
// (CAN_RAW_RECV_OWN_MSGS default off). No heap, no exceptions. On a kernel without AF_CAN, open() returns
// kUnsupported. The kernel-free parts are in socketcan_logic.hpp.
#pragma once

#include <linux/can.h>
#include <net/if.h>

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "hal/can/can_bus.hpp"
#include "hal/can/open_status.hpp"
#include "hal/can/socketcan_logic.hpp"

namespace wmr::hal {

struct SocketCanConfig {
  std::string_view iface;                   // e.g. "vcan0", "can0" (< IFNAMSIZ characters)
  std::span<const std::uint32_t> rx_ids{};  // standard ids to accept (kernel filter); empty = all
  can_err_mask_t error_mask = socketcan::kDefaultErrorMask;
  bool deliver_error_frames = false;
  int sndbuf_bytes = 0;  // SO_SNDBUF if > 0
  int rcvbuf_bytes = 0;  // SO_RCVBUF if > 0 (the kernel caps it at rmem_max)
};

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus() = default;
  ~SocketCanBus() { close(); }  // not virtual: CanBus is never deleted through a base pointer

  [[nodiscard]] OpenStatus open(const SocketCanConfig& config);
  void close();
  [[nodiscard]] bool is_open() const { return fd_ >= 0; }

  [[nodiscard]] SendResult send(const CanFrame& frame) override;
  [[nodiscard]] ReceiveResult receive(CanFrame& out, std::int64_t timeout_ns) override;
  [[nodiscard]] BusState state() const override { return state_; }
  [[nodiscard]] const BusCounters& counters() const override { return counters_; }
  void note_dropped() override { ++counters_.tx_dropped; }

  // Feeds one received kernel frame through the state/counter logic (what receive() does after
  // recvmsg). Returns true if the frame is to be handed to the caller (written to out). Public so the
  // kernel-free logic is testable without a socket.
  [[nodiscard]] bool handle_kernel_frame(const can_frame& in, std::int64_t timestamp_ns, CanFrame& out, bool& rejected);

  [[nodiscard]] int fd() const { return fd_; }
  // Frames the kernel dropped because our receive queue was full (SO_RXQ_OVFL; as of the last receive).
  [[nodiscard]] std::uint32_t kernel_drops() const { return kernel_drops_; }

 private:
  int fd_ = -1;
  bool deliver_error_frames_ = false;
  BusState state_ = BusState::kActive;
  BusCounters counters_{};
  std::uint32_t kernel_drops_ = 0;
};

// Parses "IFACE" (the part after "socketcan:"): non-empty, < IFNAMSIZ, no '/' or whitespace.
[[nodiscard]] OpenStatus check_iface_name(std::string_view iface);

}  // namespace wmr::hal
