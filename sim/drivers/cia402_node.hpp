// The emulator's impersonation of two CiA 402 drives, right and left wheel: two Cia402Drive
// (cia402_drive.hpp) on one bus endpoint, and what the emulator loop needs of them. Host-only.
//   lockstep: power_on at start; every frame -> take() (SDO answers, boot-ups are sent at once); on SYNC(k)
//     tick() (heartbeats, EMCY, timers) goes out before the localisation's pose, on_sync() (TPDO1) after it;
//     RPDO1 acts at once and closes the step when both drives sent theirs.
//   real time: SYNC -> on_sync() at once (synchronous RPDO data act at this SYNC, CiA 301); tick() every ms.
//     The t_s of take() is when the frame was received (the emulator's clock at reception); on_sync() and
//     tick() get the tick's time.
// The plant gets wheel_torque_Nm() through sim::Plant::advance_torque (no back-EMF: a torque source).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "hal/can/can_frame.hpp"
#include "sim/drivers/cia402_drive.hpp"

namespace wmr::sim::drivers {

struct Cia402NodeOptions {
  std::array<Cia402DriveOptions, 2> drive{};  // right, left (node ids 5, 6 by default: the firmware's defaults)
  Cia402NodeOptions() {
    drive[0].node_id = 5;
    drive[1].node_id = 6;
  }
};

class Cia402Node {
 public:
  Cia402Node(const Cia402NodeOptions& options, bool actuate_on_sync);

  void power_on(double t_s, std::vector<hal::CanFrame>& out);
  // A frame from the bus (not a SYNC). Returns the wheel mask (1 right, 2 left) of the RPDO1s it carried.
  unsigned take(const hal::CanFrame& f, double t_s, std::vector<hal::CanFrame>& out);
  void tick(double t_s, std::vector<hal::CanFrame>& out);
  void on_sync(const hal::CanFrame& sync, double t_s, std::vector<hal::CanFrame>& out);
  void set_wheel_angles(double right_rad, double left_rad);
  [[nodiscard]] double wheel_torque_Nm(int wheel) const {
    return drives_[static_cast<std::size_t>(wheel)].wheel_torque_Nm();
  }
  // The target torque as commanded (0x6071, wheel side, N m), whatever the drive's state: for logs.
  [[nodiscard]] double target_wheel_torque_Nm(int wheel) const;
  [[nodiscard]] const Cia402Drive& drive(int wheel) const { return drives_[static_cast<std::size_t>(wheel)]; }
  [[nodiscard]] static bool is_sync(const hal::CanFrame& f) {
    return !f.extended && !f.rtr && !f.error && f.id == hal::canopen::kCobSync;
  }

 private:
  std::array<Cia402Drive, 2> drives_;
};

// "R@T:CODE" style option values. wheel: 'R' or 'L' (0 / 1). Return false on a malformed value.
[[nodiscard]] bool parse_wheel(const std::string& s, int& wheel);

}  // namespace wmr::sim::drivers
