// The EMCY consumer of the cia402 profile (CiA 301 7.2.7): an emergency frame of a drive (0x080 + node, 8
// bytes: error code u16, error register u8, 5 bytes manufacturer-specific) decoded, and its error code mapped
// to the supervisor's fault bits by its class (CiA 301 Table 21). Pure functions. Robot code: no heap.
#pragma once

#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::drivers {

inline constexpr std::uint8_t kCia402EmcyDlc = 8;

struct Cia402Emcy {
  bool valid = false;               // 8 data bytes (else the frame is rejected and counted by the caller)
  std::uint16_t code = 0;           // error code; 0x0000: error reset / no error
  std::uint8_t error_register = 0;  // 0x1001
  [[nodiscard]] bool is_error() const { return valid && code != 0; }
};

[[nodiscard]] Cia402Emcy cia402_emcy_decode(const hal::CanFrame& f);

// Supervisor fault bits (hal/protocol MotorStatus fault bit meanings) of an EMCY error code's class: current
// -> overcurrent, voltage -> undervoltage, temperature -> overtemperature, additional modules (0x7xxx,
// sensors) -> encoder, anything else -> internal.
[[nodiscard]] std::uint8_t fault_bits_of_emcy(std::uint16_t code);

}  // namespace wmr::drivers
