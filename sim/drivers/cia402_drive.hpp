// An emulated CiA 402 servo drive in cyclic synchronous torque mode: object dictionary + SDO
// server (canopen_od.hpp), NMT + heartbeat (canopen_nmt.hpp), PDO1 mapping applied from the SDO writes, the
// CiA 402 state machine (torque only in Operation enabled), EMCY on faults, and a torque-source actuator:
// the plant gets the wheel torque gear_ratio * motor torque directly (sim::Plant::advance_torque), there is
// no back-EMF term (the drive's current loop removes it). Host-only. Time is an input (t_s).
//
//   Cia402Drive d(options);
//   d.power_on(t, out);                 // boot-up (unless never_boot)
//   d.on_frame(f, t, out);              // NMT, SDO requests (answered at once), RPDO1, heartbeats
//   d.on_sync(sync, t, out);            // SYNC: heartbeat/EMCY/fault timers; a SYNC whose length does not
//                                       // match 0x1019 -> EMCY 0x8240 and nothing else; else RPDO data
//                                       // latched since the last SYNC take effect (real-time mode), TPDOs sent
//   double tau = d.wheel_torque_Nm();   // what the actuator applies now (0 unless Operation enabled)
//
// Defaults of a stock CiA 402 drive: 0x1019 = 0 (SYNC without counter), RPDO1-4 and TPDO1-4 enabled on the
// predefined connection set's ids with the profile's predefined mappings (RPDO1 6040; RPDO2 6040 + 6060;
// RPDO3 6040 + 607A; RPDO4 6040 + 60FF; TPDO1 6041; TPDO2 6041 + 6061; TPDO3 6041 + 6064; TPDO4 6041 +
// 606C), transmission type 0xFF, until the master disables them (COB-id bit 31); an RPDO longer than its
// mapping is processed and reported (EMCY 0x8220), a shorter one dropped (EMCY 0x8210); heartbeat consumer
// 0x1016 in ms. PDO semantics: transmission types 1..240 (synchronous) and 0xFE/0xFF (RPDO: immediate; TPDO:
// sent on every SYNC as well, for simplicity). With `actuate_on_sync` (real time, CiA 301)
// a synchronous RPDO takes effect at the next SYNC; without (lockstep) at once, so the command of cycle k
// acts over [t_k, t_k+1) as the native drivers' do.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hal/can/can_frame.hpp"
#include "hal/protocol/canopen.hpp"
#include "sim/drivers/canopen_nmt.hpp"
#include "sim/drivers/canopen_od.hpp"

namespace wmr::sim::drivers {

struct Cia402DriveOptions {
  std::uint8_t node_id = 1;
  std::uint8_t master_node_id = 4;               // the default heartbeat consumer entry is empty; the master writes it
  bool actuate_on_sync = false;                  // true: synchronous RPDO data act at the next SYNC (real time)
  double gear_ratio = 48.0;                      // wheel torque = gear_ratio * motor torque (Table II: n = 48)
  std::uint32_t rated_torque_mNm = 500;          // 0x6076 default (motor side)
  std::uint16_t max_torque_permille = 2000;      // 0x6072 default
  std::int32_t increments_per_motor_rev = 4096;  // 0x6064 scaling
  // Faults (emulator options).
  bool never_boot = false;                  // silent: no boot-up, no heartbeat, no SDO answers
  bool fault_at_start = false;              // in Fault from power-on (error code start_fault_code)
  std::uint16_t start_fault_code = 0x5530;  // "data storage (EEPROM) error" as an example
  double fault_at_s = -1.0;                 // inject a fault at this time (EMCY with fault_code); < 0: never
  std::uint16_t fault_code = hal::canopen::kEmcyOvercurrent;
  double quick_stop_at_s = -1.0;   // the drive's quick-stop input at this time (Operation enabled -> Quick
                                   // stop active); < 0: never
  double heartbeat_stop_s = -1.0;  // heartbeat producer goes silent from this time (PDOs go on)
  SdoAbortInjection sdo_abort{};   // the first request to (index, sub) is aborted with code
  // Late answers: on every late_every_syncs-th SYNC (counted from 1, the one with number mod late_every_syncs ==
  // late_phase_syncs) the TPDOs carry the values sampled late_by_syncs SYNCs earlier (1..kMaxLateSyncs). 0 = never.
  std::uint32_t late_every_syncs = 0;
  std::uint32_t late_phase_syncs = 0;
  std::uint32_t late_by_syncs = 1;
  // The torque actual 0x6077 it reports follows the (clamped) target with a first-order lag of this time
  // constant, sampled at each SYNC (a drive's torque loop and its current measurement); 0 = the target at once.
  // Only the report: the torque the plant gets is the target's.
  double torque_time_constant_s = 0.0;
};

inline constexpr std::uint32_t kMaxLateSyncs = 4;

struct Cia402DriveCounters {
  std::uint64_t rpdos = 0;                // RPDO1
  std::uint64_t rpdos_other = 0;          // RPDO2-4 (enabled by default: frames of others on their ids)
  std::uint64_t rpdos_ignored = 0;        // not operational, PDO disabled, or too short
  std::uint64_t rpdo_values_refused = 0;  // a mapped object refused the value (e.g. modes of operation)
  std::uint64_t tpdos = 0;                // TPDO1
  std::uint64_t tpdos_other = 0;          // TPDO2-4
  std::uint64_t late_answers = 0;         // TPDOs sent with the previous SYNC's values (late option)
  std::uint64_t sync_length_errors = 0;   // SYNC whose length does not match 0x1019 (EMCY 0x8240)
  std::uint64_t emcys = 0;
  std::uint64_t syncs = 0;
  std::uint64_t torque_refused = 0;    // non-zero target torque while not in Operation enabled
  std::uint64_t heartbeat_events = 0;  // consumer timeouts
};

class Cia402Drive {
 public:
  explicit Cia402Drive(const Cia402DriveOptions& options);

  void power_on(double t_s, std::vector<hal::CanFrame>& out);
  void on_frame(const hal::CanFrame& f, double t_s, std::vector<hal::CanFrame>& out);
  void on_sync(const hal::CanFrame& sync, double t_s, std::vector<hal::CanFrame>& out);
  // Timers only (heartbeat producer/consumer, injected faults), without a SYNC: real time between SYNCs.
  void tick(double t_s, std::vector<hal::CanFrame>& out);

  // The actuator: motor torque (N m) applied now, and the wheel torque the plant gets.
  [[nodiscard]] double motor_torque_Nm() const;
  [[nodiscard]] double wheel_torque_Nm() const { return options_.gear_ratio * motor_torque_Nm(); }
  // Encoder: the wheel angle (rad) from the plant -> 0x6064 position actual (motor increments).
  void set_wheel_angle(double wheel_rad);

  [[nodiscard]] hal::canopen::DriveState state() const { return state_; }
  [[nodiscard]] hal::canopen::NmtState nmt_state() const { return nmt_.state(); }
  [[nodiscard]] std::uint16_t statusword() const;
  [[nodiscard]] const ObjectDictionary& od() const { return od_; }
  [[nodiscard]] ObjectDictionary& od() { return od_; }
  [[nodiscard]] const Cia402DriveCounters& counters() const { return counters_; }
  [[nodiscard]] const SdoCounters& sdo_counters() const { return sdo_.counters(); }
  [[nodiscard]] const Cia402DriveOptions& options() const { return options_; }

 private:
  void build_dictionary();
  std::uint32_t check_write(std::uint16_t index, std::uint8_t sub, std::int64_t value);
  void written(std::uint16_t index, std::uint8_t sub);
  void controlword(std::uint16_t cw);
  void enter_fault(std::uint16_t code, double t_s, std::vector<hal::CanFrame>& out);
  void emcy(std::uint16_t code, std::vector<hal::CanFrame>& out);
  void abort_connection(double t_s, std::vector<hal::CanFrame>& out);
  void apply_rpdo(std::size_t pdo, const hal::CanFrame& f);
  [[nodiscard]] hal::CanFrame build_tpdo(std::size_t pdo) const;
  [[nodiscard]] unsigned mapped_bits(std::uint16_t map_index) const;
  [[nodiscard]] bool sync_length_ok(const hal::CanFrame& sync) const;
  [[nodiscard]] bool pdo_valid(std::uint16_t comm_index) const;
  void timers(double t_s, std::vector<hal::CanFrame>& out);
  void reset_communication(double t_s, std::vector<hal::CanFrame>& out);

  Cia402DriveOptions options_;
  ObjectDictionary od_;
  SdoServer sdo_;
  NmtSlave nmt_;
  hal::canopen::DriveState state_ = hal::canopen::DriveState::kSwitchOnDisabled;
  bool booted_ = false;
  bool injected_fault_done_ = false;
  bool quick_stop_done_ = false;
  double qs_since_s_ = -1.0;
  std::uint16_t last_cw_ = 0;
  std::array<bool, hal::canopen::kPdosPerDirection> pending_rpdo_{};  // actuate_on_sync: acts at the next SYNC
  std::array<hal::CanFrame, hal::canopen::kPdosPerDirection> pending_{};
  // Late option: the TPDOs sampled at the last kMaxLateSyncs SYNCs, newest first.
  std::array<std::array<hal::CanFrame, kMaxLateSyncs>, hal::canopen::kPdosPerDirection> previous_{};
  std::uint32_t previous_count_ = 0;
  double torque_actual_permille_ = 0.0;  // the lagged torque actual (torque_time_constant_s > 0)
  double torque_sample_t_s_ = 0.0;
  bool torque_sampled_ = false;
  bool start_fault_emcy_due_ = false;
  std::vector<hal::CanFrame> scratch_;
  Cia402DriveCounters counters_{};
};

}  // namespace wmr::sim::drivers
