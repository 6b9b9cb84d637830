// CanFrame: one classic CAN 2.0 frame as the whole system sees it (bus backends, protocol codec,
// recorder, replay). Plain data, trivially copyable, no allocation. CAN FD may come later.
#pragma once

#include <array>
#include <cstdint>

namespace wmr::hal {

struct CanFrame {
  static constexpr std::uint8_t kMaxDlc = 8;                // classic CAN payload limit, bytes
  static constexpr std::uint32_t kStdIdMask = 0x7FFU;       // 11-bit identifier
  static constexpr std::uint32_t kExtIdMask = 0x1FFFFFFFU;  // 29-bit identifier

  std::uint32_t id = 0;                      // 11-bit (extended == false) or 29-bit identifier, no flag bits
  bool extended = false;                     // 29-bit identifier
  bool rtr = false;                          // remote transmission request (dlc says how many bytes are asked for)
  bool error = false;                        // error frame (id carries the error class bits, as in SocketCAN)
  std::uint8_t dlc = 0;                      // 0..8
  std::array<std::uint8_t, kMaxDlc> data{};  // bytes beyond dlc are zero
  std::int64_t timestamp_ns = 0;             // receive (or record) time, monotonic or wall clock per backend; 0 = none

  // A frame whose fields are within range (id fits its format, dlc <= 8).
  [[nodiscard]] constexpr bool valid() const { return dlc <= kMaxDlc && id <= (extended ? kExtIdMask : kStdIdMask); }

  // Content equality: id, format, flags and payload; the timestamp is not part of a frame's content.
  [[nodiscard]] friend constexpr bool same_content(const CanFrame& a, const CanFrame& b) {
    if (a.id != b.id || a.extended != b.extended || a.rtr != b.rtr || a.error != b.error || a.dlc != b.dlc) {
      return false;
    }
    for (std::uint8_t i = 0; i < a.dlc && i < kMaxDlc; ++i) {
      if (a.data[i] != b.data[i]) return false;
    }
    return true;
  }
};

}  // namespace wmr::hal
