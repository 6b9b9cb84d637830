#include "firmware/drivers/cia402_emcy.hpp"

#include "hal/protocol/canopen.hpp"

namespace wmr::drivers {

namespace {
// Supervisor fault bits (hal/protocol/wmr_protocol.hpp kFault*).
constexpr std::uint8_t kBitOvercurrent = 1U << 0U;
constexpr std::uint8_t kBitOvertemperature = 1U << 1U;
constexpr std::uint8_t kBitUndervoltage = 1U << 2U;
constexpr std::uint8_t kBitEncoder = 1U << 3U;
constexpr std::uint8_t kBitInternal = 1U << 4U;
constexpr unsigned kErrorRegisterByte = 2;
}  // namespace

Cia402Emcy cia402_emcy_decode(const hal::CanFrame& f) {
  Cia402Emcy e;
  if (f.extended || f.rtr || f.error || f.dlc != kCia402EmcyDlc) return e;
  e.valid = true;
  e.code = hal::canopen::le16(f, 0);
  e.error_register = f.data[kErrorRegisterByte];
  return e;
}

std::uint8_t fault_bits_of_emcy(std::uint16_t code) {
  switch (code & 0xF000U) {
    case 0x2000U:
      return kBitOvercurrent;  // current
    case 0x3000U:
      return kBitUndervoltage;  // voltage
    case 0x4000U:
      return kBitOvertemperature;  // temperature
    case 0x7000U:
      return kBitEncoder;  // additional modules (0x73xx sensors)
    default:
      return kBitInternal;
  }
}

}  // namespace wmr::drivers
