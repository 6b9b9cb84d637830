// The VESC CAN frame codec: what hal/protocol/vesc.dbc describes, as constants and big-endian field access.
// Checked against the VESC firmware (vedderb/bldc comm/comm_can.c: comm_can_set_duty, comm_can_set_current,
// comm_can_send_status1/4/5, decode_msg; datatypes.h CAN_PACKET_ID; util/buffer.c buffer_append_int16/32)
// and vesc.dbc (tests/drivers/vesc_scales_check.py pins the DBC to those constants, vesc_dbc_check.py
// decodes frames built with this codec by canmatrix):
//   every frame has a 29-bit id = (command_id << 8) | vesc_id; a VESC takes commands for its own id or 255;
//   payloads are big-endian.
//   SET_DUTY (0)     4 bytes: int32 duty * 100000
//   SET_CURRENT (1)  4 bytes: int32 current_A * 1000
//   STATUS (9)       int32 ERPM, int16 motor current * 10 (A), int16 duty now * 1000
//   STATUS_4 (16)    int16 FET temp * 10, int16 motor temp * 10 (degC), int16 input current * 10 (A),
//                    int16 PID position * 50 (deg)
//   STATUS_5 (27)    int32 tachometer (electrical steps), int16 input voltage V_in * 10, int16 reserved
// Used by the firmware's vesc driver profile (firmware/drivers/vesc_profile.*) and the emulated VESCs
// (sim/drivers/vesc_node.*). Header only, no heap.
#pragma once

#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::hal::protocol::vesc {
inline constexpr std::uint32_t kCmdSetDuty = 0;
inline constexpr std::uint32_t kCmdSetCurrent = 1;
inline constexpr std::uint32_t kCmdStatus = 9;
inline constexpr std::uint32_t kCmdStatus4 = 16;
inline constexpr std::uint32_t kCmdStatus5 = 27;
inline constexpr double kDutyScale = 100000.0;       // SET_DUTY: int32 duty * 1e5
inline constexpr double kCurrentScale = 1000.0;      // SET_CURRENT: int32 A * 1e3
inline constexpr double kStatusCurrentScale = 10.0;  // STATUS: A * 10
inline constexpr double kStatusDutyScale = 1000.0;   // STATUS: duty * 1e3
inline constexpr double kTempScale = 10.0;           // STATUS_4: degC * 10
inline constexpr double kInCurrentScale = 10.0;      // STATUS_4: A * 10
inline constexpr double kPidPosScale = 50.0;         // STATUS_4: deg * 50
inline constexpr double kVinScale = 10.0;            // STATUS_5: V * 10
inline constexpr std::uint8_t kBroadcastId = 255;

[[nodiscard]] constexpr std::uint32_t frame_id(std::uint32_t command, std::uint8_t vesc_id) {
  return (command << 8U) | vesc_id;
}
inline void put_be32(std::uint8_t* p, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  p[0] = static_cast<std::uint8_t>(u >> 24U);
  p[1] = static_cast<std::uint8_t>(u >> 16U);
  p[2] = static_cast<std::uint8_t>(u >> 8U);
  p[3] = static_cast<std::uint8_t>(u);
}
inline void put_be16(std::uint8_t* p, std::int16_t v) {
  const auto u = static_cast<std::uint16_t>(v);
  p[0] = static_cast<std::uint8_t>(u >> 8U);
  p[1] = static_cast<std::uint8_t>(u);
}
[[nodiscard]] inline std::int32_t get_be32(const std::uint8_t* p) {
  return static_cast<std::int32_t>((static_cast<std::uint32_t>(p[0]) << 24U) |
                                   (static_cast<std::uint32_t>(p[1]) << 16U) |
                                   (static_cast<std::uint32_t>(p[2]) << 8U) | static_cast<std::uint32_t>(p[3]));
}
[[nodiscard]] inline std::int16_t get_be16(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>((static_cast<std::uint32_t>(p[0]) << 8U) | p[1]));
}
// A 4-byte command frame (SET_DUTY / SET_CURRENT) with the raw int32 value.
[[nodiscard]] inline CanFrame command_frame(std::uint32_t command, std::uint8_t vesc_id, std::int32_t raw) {
  CanFrame f;
  f.id = frame_id(command, vesc_id);
  f.extended = true;
  f.dlc = 4;
  put_be32(f.data.data(), raw);
  return f;
}
}  // namespace wmr::hal::protocol::vesc
