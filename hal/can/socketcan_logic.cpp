#include "hal/can/socketcan_logic.hpp"

#include <cstring>

namespace wmr::hal::socketcan {

bool to_kernel(const CanFrame& f, can_frame& out) {
  if (!f.valid()) return false;
  std::memset(&out, 0, sizeof out);
  canid_t id = f.id;
  if (f.extended) id |= CAN_EFF_FLAG;
  if (f.rtr) id |= CAN_RTR_FLAG;
  if (f.error) id = (f.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  out.can_id = id;
  out.len = f.dlc;
  for (std::uint8_t i = 0; i < f.dlc; ++i) out.data[i] = f.data[i];
  return true;
}

bool from_kernel(const can_frame& in, CanFrame& out) {
  if (in.len > CanFrame::kMaxDlc) return false;
  CanFrame f;
  f.error = (in.can_id & CAN_ERR_FLAG) != 0U;
  f.extended = !f.error && (in.can_id & CAN_EFF_FLAG) != 0U;
  f.rtr = !f.error && (in.can_id & CAN_RTR_FLAG) != 0U;
  if (f.error) {
    f.id = in.can_id & CAN_ERR_MASK;
  } else {
    f.id = in.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  }
  f.dlc = in.len;
  for (std::uint8_t i = 0; i < in.len; ++i) f.data[i] = in.data[i];
  out = f;
  return true;
}

std::size_t make_filters(std::span<const std::uint32_t> ids, bool extended, std::span<can_filter> out) {
  if (ids.empty() || ids.size() > out.size()) return 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const std::uint32_t limit = extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    if (ids[i] > limit) return 0;
    out[i].can_id = ids[i] | (extended ? CAN_EFF_FLAG : 0U);
    // Compare the id bits, the EFF flag (so 0x201 does not match extended 0x201) and the RTR flag (data
    // frames only).
    out[i].can_mask = (extended ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
  }
  return ids.size();
}

BusState next_state(const can_frame& err, BusState current) {
  if ((err.can_id & CAN_ERR_FLAG) == 0U) return current;
  const canid_t cls = err.can_id & CAN_ERR_MASK;
  if ((cls & CAN_ERR_BUSOFF) != 0U) return BusState::kBusOff;
  if ((cls & CAN_ERR_RESTARTED) != 0U) return BusState::kActive;
  if (current == BusState::kBusOff) return current;
  if ((cls & CAN_ERR_CRTL) != 0U && err.len >= 2) {
    const std::uint8_t c = err.data[1];
    if ((c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0U) return BusState::kPassive;
    if ((c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0U) return BusState::kWarning;
    if ((c & CAN_ERR_CRTL_ACTIVE) != 0U) return BusState::kActive;
  }
  return current;
}

}  // namespace wmr::hal::socketcan
