// The CiA 402 power state machine as the master walks it (CiA 402-2 Figure "state machine", Table 30
// statusword, Table 31 controlword): a pure function from the drive's statusword (and the controlword sent
// last) to the next controlword, and the check whether a statusword can follow a controlword at all.
// Header-only, constexpr, no state: robot code, tested directly (tests/cia402/cia402_walk_test.cpp).
#pragma once

#include <cstdint>

#include "hal/protocol/canopen.hpp"

namespace wmr::drivers {

struct Cia402WalkStep {
  std::uint16_t controlword = hal::canopen::kCwShutdown;
  bool fault_reset = false;  // this controlword is a fault reset (rising edge of bit 7): counted by the caller
  bool enabled = false;      // the drive is in Operation enabled and 0x0F was sent last: the walk is done
};

// Towards Operation enabled: Fault -> 0x80 (bit 7 rising: transition 15), and 0x00 in the cycle after a reset
// so that the next reset is again a rising edge; Switch on disabled -> 0x06 (2); Ready to switch on -> 0x07 (3);
// Switched on -> 0x0F (4); Quick stop active -> 0x00 (12: disable voltage, then the walk again); anything
// else (not ready to switch on, unknown) -> 0x06.
[[nodiscard]] constexpr Cia402WalkStep cia402_walk(std::uint16_t statusword, std::uint16_t last_controlword) {
  namespace co = hal::canopen;
  using co::DriveState;
  Cia402WalkStep s;
  switch (co::decode_statusword(statusword)) {
    case DriveState::kFault:
    case DriveState::kFaultReactionActive:
      if ((last_controlword & co::kCwFaultReset) != 0) {
        s.controlword = co::kCwDisableVoltage;
      } else {
        s.controlword = co::kCwFaultReset;
        s.fault_reset = true;
      }
      break;
    case DriveState::kSwitchOnDisabled:
      s.controlword = co::kCwShutdown;
      break;
    case DriveState::kReadyToSwitchOn:
      s.controlword = co::kCwSwitchOn;
      break;
    case DriveState::kSwitchedOn:
      s.controlword = co::kCwEnableOperation;
      break;
    case DriveState::kOperationEnabled:
      s.controlword = co::kCwEnableOperation;
      s.enabled = last_controlword == co::kCwEnableOperation;
      break;
    case DriveState::kQuickStopActive:
      s.controlword = co::kCwDisableVoltage;
      break;
    default:
      s.controlword = co::kCwShutdown;
      break;
  }
  return s;
}

// Can a drive that was told `controlword` (and kept it long enough for its transition) report `statusword`
// without a cause of its own (fault, quick-stop input, loss of voltage)? Enable operation 0x0F from Operation
// enabled must stay Operation enabled; disable operation 0x07 leads to Switched on. Used on a window of recent
// controlwords: a statusword no controlword of the window explains is the drive's own event (or a spoof).
[[nodiscard]] constexpr bool cia402_explains(std::uint16_t controlword, std::uint16_t statusword) {
  namespace co = hal::canopen;
  using co::DriveState;
  const DriveState st = co::decode_statusword(statusword);
  switch (controlword) {
    case co::kCwEnableOperation:
      return st == DriveState::kOperationEnabled;
    case co::kCwSwitchOn:
      return st == DriveState::kSwitchedOn;
    default:
      return true;
  }
}

}  // namespace wmr::drivers
