// The VESC driver profile: two VESC motor controllers (one per wheel) on the CAN bus.
// Frame formats checked against the VESC firmware (vedderb/bldc, comm/comm_can.c: comm_can_set_duty,
// comm_can_set_current, comm_can_send_status1/4/5, decode_msg) and hal/protocol/vesc.dbc:
//   every frame has a 29-bit id = (command_id << 8) | vesc_id; a VESC takes commands for its own id or 255;
//   payloads are big-endian.
//   out: SET_DUTY (0)     4 bytes: int32 duty * 100000
//        SET_CURRENT (1)  4 bytes: int32 current_A * 1000 (we send 0: disable)
//   in:  STATUS (9)       int32 ERPM, int16 motor current * 10 (A), int16 duty now * 1000
//        STATUS_4 (16)    int16 FET temp * 10, int16 motor temp * 10 (degC), int16 input current * 10 (A),
//                         int16 PID position * 50 (deg)
//        STATUS_5 (27)    int32 tachometer (electrical steps), int16 input voltage V_in * 10, int16 reserved
// Command: the paper's input is the armature voltage u_a; a VESC in duty mode applies u_a = duty * V_in,
// so duty = u_a / V_in (battery sag compensated exactly), V_in from the wheel's latest STATUS_5 + 0.05 V
// (the VESC truncates V_in * 10: the middle of the 0.1 V interval; the configured nominal voltage until the
// first STATUS_5), clamped to +-max_duty (counted: duty_clamped),
// rounded to the 1e-5 LSB. (The VESC's own sender truncates toward 0; we round to nearest.)
// Disable (supervisor not driving, and every way out): SET_CURRENT 0, not SET_DUTY 0. SET_CURRENT 0 releases
// the motor (the VESC switches its bridge off below its minimum current: zero torque, the wheel coasts),
// the state the VESC itself goes to on its command timeout (default timeout brake current 0), so
// "firmware off" and "firmware dead" are the same state. Duty 0 would keep the bridge switching and
// short the windings: active braking, with braking currents set by the back-EMF of a wheel that is
// pushed, rolling downhill or still turning fast after a fault. The firmware commands a stop, it does
// not decide the braking; a user who wants braking configures the VESC's timeout brake current.
// Health: the VESC broadcasts no fault code in STATUS 1-5 and has no heartbeat: the status stream is the
// liveness signal. Status older than status_timeout_cycles (data age: receive timestamp, or the cycle of
// arrival in lockstep: VESC statuses carry no counter) -> driver_status_stale ("driver lost"); V_in below
// min_input_V (when > 0) -> fault bit undervoltage.
// V_in plausibility (STATUS_5 is unauthenticated: a third node can send any V_in, and duty = u_a / V_in makes
// a low one a high duty): a sample outside [min_input_V, max_input_V], or more than vin_step_max_V from
// the wheel's last plausible one, is not used for the duty (counted: vin_implausible); kVinImplausibleRun
// of them in a row, or the two wheels' plausible V_in more than vin_agree_V apart (one battery feeds both),
// are fault bit internal (the firmware stops: DriverFault). The duty is computed from the last plausible
// V_in clamped to [min_input_V, max_input_V]: a forged V_in never raises the duty above u_a / min_input_V.
// Commanded vs reported (a SET_DUTY from a third node, or a VESC that ignores us): STATUS's duty now is
// compared with the duties of the last kDutyHistory commands (0 for a release, always accepted: the VESC's
// timeout and a release both report 0); more than kDutyTolerance from all of them in kDutyMismatchStatuses
// cycles in a row -> applied_mismatch (FaultReason 13, as the native applied-voltage check). A cycle with a
// mismatching STATUS counts as a mismatch whatever other STATUS frames of the wheel said in it (a third
// node's STATUS with our duty, sent beside the VESC's own, does not clear it).
// Frames with another vesc id, and 11-bit frames that FirmwareCycle did not take, are ignored and counted
// (frames_foreign_id, frames_std_ignored).
// Lockstep: the emulator answers Sync(k) with STATUS, STATUS_4, STATUS_5 per wheel; the answer is complete
// when both STATUS_5 arrived. Without a counter, a late answer after a lockstep timeout is taken for the
// next cycle's (the timeout itself is already FAULT plant_lost).
// Frames per cycle: 2 (SET_DUTY or SET_CURRENT, R and L); shut-down 2 (SET_CURRENT 0, R and L).
#pragma once

#include "firmware/drivers/driver_profile.hpp"
#include "hal/protocol/vesc_codec.hpp"

namespace wmr::drivers {

// The VESC frame codec (ids, scales, big-endian fields) is hal/protocol/vesc_codec.hpp, beside vesc.dbc.
namespace vesc = hal::protocol::vesc;

// Commanded vs reported duty (see the file comment): the STATUS duty LSB is 1e-3 and our command's 1e-5, so
// 2e-3 covers both roundings; 2 statuses in a row, as the native check; 4 commands kept (80 ms at 50 Hz:
// a status answers the command of the previous cycle in lockstep, of the last 1-2 in real time).
inline constexpr double kDutyTolerance = 0.002;
inline constexpr std::uint32_t kDutyMismatchStatuses = 2;
inline constexpr std::size_t kDutyHistory = 4;
// Implausible V_in samples in a row before the fault (one is a glitch, two at 50 Hz is a stream).
inline constexpr std::uint32_t kVinImplausibleRun = 2;
// The lowest V_in a duty is ever computed from when min_input_V is 0 (off): vesc_nominal_V's own minimum.
inline constexpr double kVinFloor_V = 1.0;

// Defaults: the key table (firmware/config/robot_config.cpp) is the definition; these equal it.
struct VescParams {
  std::array<std::uint8_t, kWheels> ids{1, 2};  // VESC controller ids of the right and left wheel (0..254)
  double nominal_V = 24.0;                      // V_in assumed until the wheel's first STATUS_5
  double max_duty = 0.95;                       // |duty| clamp (0, 1]
  std::uint32_t status_timeout_cycles = 3;      // status older than this: driver lost (driver_status_stale)
  double min_input_V = 18.0;                    // V_in below this (when > 0): fault bit undervoltage
  double max_input_V = 30.0;                    // V_in above this: implausible
  double vin_step_max_V = 2.0;                  // |V_in - last plausible V_in| per STATUS_5 above this: implausible
  double vin_agree_V = 2.0;                     // |V_in right - V_in left| above this: fault (one battery)
};

class VescProfile {
 public:
  using Params = VescParams;
  explicit VescProfile(const VescParams& params = VescParams{}) : params_(params) {}

  bool take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode);
  std::size_t emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out);
  [[nodiscard]] WheelHealth health(std::size_t wheel, std::uint64_t k) const;
  [[nodiscard]] bool ready() const { return true; }  // no start-up sequence: a VESC takes commands at once
  [[nodiscard]] unsigned answer_bits(const hal::CanFrame& f, std::uint64_t k) const;
  [[nodiscard]] unsigned answer_mask() const { return 3U; }
  std::size_t shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const;
  [[nodiscard]] std::uint32_t status_stale_cycles(std::uint32_t /*fallback*/) const {
    return params_.status_timeout_cycles;
  }
  [[nodiscard]] const DriverCounters& counters() const { return counters_; }
  [[nodiscard]] const VescParams& params() const { return params_; }

  // What the last emit() sent for wheel i: the duty (0 when disabled) and the V_in it was computed with.
  [[nodiscard]] double last_duty(std::size_t wheel) const { return last_duty_[wheel]; }
  [[nodiscard]] double input_voltage_V(std::size_t wheel) const;
  [[nodiscard]] std::int32_t erpm(std::size_t wheel) const { return views_[wheel].erpm; }
  [[nodiscard]] std::int32_t tachometer(std::size_t wheel) const { return views_[wheel].tacho; }
  // 29-bit frames by packet id (id >> 8, vedderb/bldc datatypes.h CAN_PACKET_ID): what a VESC sends (STATUS
  // 9, STATUS_2..5 14/15/16/27, STATUS_6 58, PONG 18) is feedback; SET_DUTY, SET_CURRENT(_BRAKE / _REL /
  // _HANDBRAKE), SET_RPM, SET_POS are commands; every other packet (buffers, configuration writes,
  // SHUTDOWN, ...) is a reconfiguration. wheel: the frame's controller id (id & 0xFF) is a configured one
  // (a command to 255 reaches both: wheel -1).
  [[nodiscard]] FrameClass classify(const hal::CanFrame& f) const;
  [[nodiscard]] static FrameClass classify_any(const hal::CanFrame& f);

 private:
  struct View {
    bool seen = false;
    std::int64_t status_k = 0;  // data cycle index of the newest status of any kind
    std::int32_t erpm = 0;
    double current_A = 0.0;
    double duty_now = 0.0;
    double temp_fet_degC = 0.0;
    double temp_motor_degC = 0.0;
    double current_in_A = 0.0;
    std::int32_t tacho = 0;
    bool vin_seen = false;
    double vin_V = 0.0;           // the last plausible V_in
    double vin_reported_V = 0.0;  // the last reported V_in (plausible or not)
    std::uint32_t vin_implausible_run = 0;
    std::uint32_t duty_mismatch_run = 0;  // cycles in a row with a mismatching STATUS
    bool mismatch_seen = false;
    std::uint64_t mismatch_k = 0;  // the cycle of the last mismatching STATUS
  };
  void check_duty(std::size_t wheel, double duty_now, std::uint64_t k);
  [[nodiscard]] int wheel_of(std::uint8_t vesc_id) const;

  VescParams params_;
  std::array<View, kWheels> views_{};
  std::array<double, kWheels> last_duty_{0.0, 0.0};
  // The duties of the last kDutyHistory emit() calls per wheel (0 for a release), newest at sent_next_ - 1.
  std::array<std::array<double, kWheels>, kDutyHistory> sent_duty_{};
  std::size_t sent_count_ = 0;
  DriverCounters counters_{};
};

}  // namespace wmr::drivers
