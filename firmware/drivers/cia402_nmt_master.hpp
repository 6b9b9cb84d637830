// The NMT master of the cia402 profile (CiA 301 7.2.8): the commands the firmware sends to a drive (reset
// communication at start-up, start after the configuration, stop at shut-down) and what the master knows
// of the drive's NMT state from its heartbeats and boot-up. Robot code: no heap.
//   A heartbeat sent before the drive answered the NMT start (pre-operational, up to one producer period
//   old) says nothing about the started drive: the reported state is judged only from heartbeats received
//   once the drive answered the start with a TPDO (answered), a boot-up from the moment the start was sent.
#pragma once

#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::drivers {

enum class Cia402NmtCommand : std::uint8_t { kResetCommunication, kStart, kStop };

// The NMT frame (0x000, 2 bytes: command specifier, node) for one drive.
[[nodiscard]] hal::CanFrame cia402_nmt_frame(Cia402NmtCommand c, std::uint8_t node);

class Cia402NmtSlaveView {
 public:
  // The NMT start went out: from now on a boot-up is a fault; the state counts once the drive answered.
  void start_sent() {
    started_ = true;
    state_valid_ = false;
  }
  // A heartbeat (or boot-up) with NMT state s; answered: the drive has answered the start (a TPDO1 seen).
  void on_heartbeat(std::uint8_t s, bool answered);
  // The drive rebooted after the start, or reports a state other than operational since it answered it.
  [[nodiscard]] bool left_operational() const;
  [[nodiscard]] bool booted_after_start() const { return bootup_after_start_; }
  [[nodiscard]] std::uint8_t state() const { return state_; }

 private:
  bool started_ = false;
  bool state_valid_ = false;
  bool bootup_after_start_ = false;
  std::uint8_t state_ = 0;
};

}  // namespace wmr::drivers
