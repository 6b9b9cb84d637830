// The emulator's impersonation of two VESC motor controllers, one per wheel. Host-only (sim/).
// Frame formats: hal/protocol/vesc_codec.hpp (checked against vedderb/bldc comm_can.c) and
// hal/protocol/vesc.dbc.
//  - Commands: SET_DUTY (duty -1..1, clamped to +-max_duty as a VESC clamps to l_max_duty) and SET_CURRENT
//    (0 A: the motor is released, its bridge off: the wheel coasts; a non-zero current is not modelled
//    and counted as unsupported, the motor then coasts too). Each VESC takes frames with its own id or 255.
//  - Output to the plant: in duty mode u_a = duty * V_in (the TRUE battery voltage, not the quantised one
//    reported); released: zero armature current, i.e. the plant's input equals the back-EMF
//    u_a = (ka2 / ka1) * wheel rate (Table II: tau = ka1 u - ka2 X1 v = 0), held over the period.
//  - Own command timeout: no command for timeout_s -> released (as a VESC with timeout brake current 0).
//  - Status: STATUS (9), STATUS_4 (16), STATUS_5 (27) per wheel: lockstep, with every answer to Sync(k)
//    (deterministic); real time, at status_rate_hz.
//  - Battery (optional sag): V_in(t) = V0 - drain_V_per_s * t - R_int * I_in, I_in = sum of duty_i * i_a_i
//    of the previous period (ideal buck converter), i_a = (u - back-EMF) / r_a with r_a = ka2 / ka1^2
//    (k_tau = k_b in SI units), floored at min_V. STATUS_5 reports V_in * 10 truncated (as the VESC's cast).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "hal/can/can_frame.hpp"
#include "hal/protocol/vesc_codec.hpp"
#include "sim/plant_params.hpp"

namespace wmr::sim::drivers {

struct VescNodeOptions {
  std::array<std::uint8_t, 2> ids{1, 2};  // right, left
  double max_duty = 0.95;                 // the VESC's own duty limit
  double timeout_s = 0.5;                 // command timeout: released after this long without a command
  double status_rate_hz = 50.0;           // real time: status messages per second
  double battery_V = 24.0;                // V0
  double drain_V_per_s = 0.0;             // battery sag over time (0: none)
  double internal_resistance_ohm = 0.0;   // battery sag with the load current (0: none)
  double min_V = 6.0;                     // the sag model never goes below this
};

struct VescNodeCounters {
  std::uint64_t commands = 0;     // SET_DUTY / SET_CURRENT for one of our ids
  std::uint64_t foreign_id = 0;   // VESC frames for other ids (ignored)
  std::uint64_t std_frames = 0;   // 11-bit frames handed to the node (not VESC frames)
  std::uint64_t rejected = 0;     // our id, bad DLC
  std::uint64_t unsupported = 0;  // SET_CURRENT != 0, other commands for our id
  std::uint64_t duty_clamped = 0;
  std::uint64_t timeouts = 0;  // periods with a VESC released by its own timeout
};

class VescNode {
 public:
  explicit VescNode(const VescNodeOptions& options, const PlantParams& plant);

  // A frame from the bus. Returns the wheel (0/1) a command was for, or -1 (not a command for us).
  // The command is PENDING until commit(wheel, t) (lockstep: at the end of the step it belongs to;
  // real time: at once).
  int take(const hal::CanFrame& f);
  void commit(int wheel, double t_s);
  // The plant input of wheel i over the next period at time t, given the wheel rates (rad/s).
  [[nodiscard]] double applied_V(int wheel, double t_s, double wheel_rate_radps) const;
  // One period [t_s, t_s + dt_s) under u_V with the wheel rates at t_s: armature currents, tachometer, and
  // the battery's V_in for the next period.
  void step(double t_s, double dt_s, const std::array<double, 2>& u_V, const std::array<double, 2>& rate_radps);
  [[nodiscard]] double input_V() const { return vin_V_; }
  // STATUS, STATUS_4, STATUS_5 for both wheels (STATUS_5 of both last: the firmware's lockstep answer).
  void status_frames(double t_s, const std::array<double, 2>& rate_radps, std::vector<hal::CanFrame>& out);
  [[nodiscard]] bool released(int wheel, double t_s) const;
  // The tachometer STATUS_5 reports from now on: the emulator's wheel encoder (sim/wheel_encoders.hpp,
  // quantised and wrapping) instead of the node's own estimate.
  void set_tachometer(int wheel, std::int32_t steps) {
    wheels_[static_cast<std::size_t>(wheel)].tacho_counts = steps;
    wheels_[static_cast<std::size_t>(wheel)].tacho_external = true;
  }
  [[nodiscard]] double duty(int wheel) const { return wheels_[static_cast<std::size_t>(wheel)].duty; }
  [[nodiscard]] const VescNodeCounters& counters() const { return counters_; }
  [[nodiscard]] const VescNodeOptions& options() const { return options_; }
  // Electrical revolutions: the emulated motor has pole_pairs pole pairs and the plant's gear ratio n
  // (ka2/ka1 = n k_b is not the ratio; ERPM here = wheel rpm * kErpmPerWheelRpm, a fixed documented factor).
  static constexpr double kErpmPerWheelRpm = 7.0 * 48.0;  // 7 pole pairs, 48:1 gear (Table I-style robot)

 private:
  struct Wheel {
    double duty = 0.0;    // applied duty (released: 0)
    bool release = true;  // SET_CURRENT 0 (or never commanded)
    double last_cmd_t = -1e300;
    bool pending = false;
    double pending_duty = 0.0;
    bool pending_release = true;
    double tacho = 0.0;           // electrical steps (6 per electrical revolution)
    bool tacho_external = false;  // set_tachometer() was called: report tacho_counts
    std::int32_t tacho_counts = 0;
    double i_a_A = 0.0;  // armature current of the last period
  };
  VescNodeOptions options_;
  double emf_V_per_radps_;  // ka2 / ka1
  double r_a_ohm_;          // ka2 / ka1^2
  std::array<Wheel, 2> wheels_{};
  double vin_V_;
  double last_status_t_ = -1e300;
  VescNodeCounters counters_{};
};

}  // namespace wmr::sim::drivers
