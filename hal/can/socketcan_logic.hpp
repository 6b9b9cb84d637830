// The kernel-free logic of the SocketCAN backend, separate so it is unit-tested on hosts without AF_CAN:
// CanFrame <-> struct can_frame, CAN_RAW_FILTER setup, error-frame interpretation (bus state), and the
// default error mask. See socketcan_bus.hpp.
#pragma once

#include <linux/can.h>
#include <linux/can/error.h>

#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/can/can_bus.hpp"

namespace wmr::hal::socketcan {

inline constexpr std::size_t kMaxFilters = 32;

// Error classes we ask the kernel for (CAN_RAW_ERR_FILTER): everything, so state changes (controller
// warning/passive, bus-off, restarted) and bus errors are seen.
inline constexpr can_err_mask_t kDefaultErrorMask = CAN_ERR_MASK;

// CanFrame -> kernel frame (flags into can_id, bytes beyond dlc zero). False if f is not valid().
[[nodiscard]] bool to_kernel(const CanFrame& f, can_frame& out);
// Kernel frame -> CanFrame (timestamp 0). False if the length is above 8.
[[nodiscard]] bool from_kernel(const can_frame& in, CanFrame& out);

// One exact-match filter per id: data frames (not RTR) with this 11-bit id (or 29-bit if extended).
// Returns the number of filters written, 0 if ids is empty, has more than out.size() entries, or an id
// out of range (the caller then refuses to open rather than silently receive everything).
[[nodiscard]] std::size_t make_filters(std::span<const std::uint32_t> ids, bool extended, std::span<can_filter> out);

// The bus state after an error frame (CAN_ERR_FLAG set) given the current one:
//  CAN_ERR_BUSOFF -> kBusOff; CAN_ERR_RESTARTED -> kActive; CAN_ERR_CRTL data[1]: ACTIVE -> kActive,
//  RX/TX_PASSIVE -> kPassive, RX/TX_WARNING -> kWarning (the worst reported wins; nothing but a restart
//  leaves bus-off). Other error classes (protocol, ACK, bus error, ...) leave the state unchanged.
[[nodiscard]] BusState next_state(const can_frame& err, BusState current);

}  // namespace wmr::hal::socketcan
