// The plant emulator as CAN nodes: the sim::Plant behind the wire protocol of
// hal/protocol/wmr.dbc. Three nodes share one bus endpoint:
//  - two motor drivers (1 right, 2 left): apply MotorCommand voltages (mode off -> 0 V), own command
//    watchdog (no fresh command for watchdog_s -> 0 V, status bit 7), MotorStatus each period, Heartbeat
//    every 100 ms, optional fault-bit injection (a faulted driver applies 0 V), EStop -> 0 V until reset;
//    each driver checks its MotorCommand stream end to end (hal/protocol/e2e.hpp: CRC by the codec, alive
//    counter by an e2e::Receiver) and applies only kInitial/kOk/kOkSomeLost commands; every rejection is
//    counted (EmulatorCounters::e2e, decode.bad_crc). A command's age is judged by its counter: it is dated
//    by the Sync(k) with the same counter (lockstep: the step it belongs to; real time: when Sync(k) was
//    received), never by when the driver happened to read it. Real time drains the bus completely every
//    1 ms tick (rejected datagrams are counted and skipped), so a flood cannot queue old commands up;
//  - a localisation node: PoseXY + PoseHeading each period (P_0 from the plant's noisy y, pose_wire.hpp),
//    optionally silent over [pose_stop_s, pose_resume_s).
// Modes:
//  - lockstep: on Sync(k) answer with the measurements at t_k = k dt (heartbeats every 5th step,
//    injected EStop/EStopReset, PoseXY, PoseHeading, MotorStatus right, MotorStatus left - the two status
//    frames last: the firmware waits for them), then wait for the two MotorCommands of step k and
//    integrate one period under them. A repeated Sync(k) re-sends the same answer (no second
//    measurement is drawn).
//  - realtime: integrate in 1 ms steps on its own monotonic clock under the latest commands (zero-order
//    hold), publish every period.
// Host-only (sim/): the standard library is allowed here.
#pragma once

#include <array>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "firmware/control/trajectory.hpp"
#include "firmware/drivers/driver_profile.hpp"
#include "hal/can/can_bus.hpp"
#include "hal/clock/clock.hpp"
#include "hal/protocol/e2e.hpp"
#include "hal/protocol/secoc.hpp"
#include "hal/protocol/wmr_protocol.hpp"
#include "sim/drivers/cia402_node.hpp"
#include "sim/drivers/vesc_node.hpp"
#include "sim/node/fingerprint_watch.hpp"
#include "sim/plant.hpp"
#include "sim/wheel_encoders.hpp"

namespace wmr::sim::node {

enum class EmulatorMode : std::uint8_t { kRealtime = 0, kLockstep = 1 };

struct EmulatorOptions {
  EmulatorMode mode = EmulatorMode::kLockstep;
  double period_s = 0.02;          // publication period (50 Hz)
  double realtime_step_s = 1e-3;   // realtime: integration tick
  double realtime_phase_s = 0.01;  // realtime: publish at phase + j period (half a period away from the
                                   // firmware's cycle starts, so each cycle sees exactly one new sample)
  bool realtime_wait_sync = true;  // realtime: t = 0 at the first Sync from the firmware
  std::uint64_t steps = 0;         // lockstep: stop after this many steps (0 = until stopped / idle)
  double duration_s = 0.0;         // realtime: stop after this long (0 = until stopped)
  double watchdog_s = 0.1;         // driver command watchdog
  double idle_timeout_s = 30.0;    // lockstep: give up when no Sync arrives for this long
  double command_timeout_s = 1.0;  // lockstep: integrate without fresh commands after this long (watchdog rules)
  // Lockstep: poll the bus up to this long before each blocking wait (hal/can/spin_wait.hpp: the firmware's
  // commands are taken without a wake-up when they come within it). 0 = block at once. Same results with any.
  std::int64_t lockstep_spin_ns = 0;
  // The drivers' position counters (sim/wheel_encoders.hpp): counts per wheel revolution of the native
  // MotorStatus EncoderTicks and of the VESC STATUS_5 tachometer (the robot configuration's [localisation]
  // keys: localisation::counts_per_wheel_rev); the CiA 402 drives use their own scaling (cia402 options).
  double native_counts_per_wheel_rev = 4096.0 * 48.0;
  double vesc_counts_per_wheel_rev = 6.0 * 7.0 * 48.0;
  // The localisation node (PoseXY, PoseHeading, its heartbeat 0x703). Off: a robot without external
  // localisation (the firmware on wheel odometry, or an external sender such as tools/localisation).
  bool localisation = true;
  // A driver whose position counter counts DOWN when its wheel turns forwards (right, left): a mirrored
  // motor the driver does not invert ([localisation] right_polarity / left_polarity = inverted matches it).
  std::array<bool, 2> counter_inverted{false, false};
  // Called with every published measurement (t, P_0 and heading as the localisation node would send them),
  // whether the node is on or not: wmr-emulator --pose-out feeds an external sender (tools/localisation).
  std::function<void(double t_s, double x0_m, double y0_m, double phi_rad)> pose_out;
  // Fault injection (times on the emulator's clock: t_k in lockstep, seconds since start in realtime).
  double pose_stop_s = -1.0;    // no pose frames for t in [pose_stop_s, pose_resume_s)
  double pose_resume_s = -1.0;  // < 0: never resume
  double estop_at_s = -1.0;     // send one EStop (reason Test)
  double reset_at_s = -1.0;     // send one EStopReset
  double fault_at_s = -1.0;     // driver fault bits on over [fault_at_s, fault_clear_s)
  double fault_clear_s = -1.0;
  std::uint8_t fault_bits = hal::protocol::kFaultOvercurrent;
  int fault_driver = 2;  // 1 right, 2 left, 3 both
  // A broken output stage: from applied_offset_at_s on, the driver(s) apply (and report in MotorStatus)
  // their output + applied_offset_V, saturated to +-24 V (the firmware's FaultReason 13 must catch it).
  double applied_offset_at_s = -1.0;  // < 0: never
  double applied_offset_V = 0.0;
  int applied_offset_driver = 1;  // 1 right, 2 left, 3 both
  // Which motor drivers the emulator impersonates: native (wmr.dbc, default) or vesc
  // (sim/drivers/vesc_node.hpp: no native driver heartbeats / MotorStatus; VESC statuses instead, SET_DUTY
  // applied as duty * V_in; the native fault injections above act on native drivers only).
  wmr::drivers::ProfileKind driver_profile = wmr::drivers::ProfileKind::kNative;
  sim::drivers::VescNodeOptions vesc{};
  // The robot configuration's fingerprint this emulator was started with (firmware/config): the firmware's
  // ConfigFingerprint frames (0x382) are judged by their slot (sim/node/fingerprint_watch.hpp); a settled
  // slot with another value is counted and warned about (one stderr line, once); a spoof is counted only.
  bool check_config_fingerprint = false;
  std::uint32_t config_fingerprint = 0;
  // cia402 (sim/drivers/cia402_node.hpp): two CiA 402 drives (node ids, fault injections per drive); the
  // plant is driven by their torques (Plant::advance_torque: a torque source, no back-EMF). The loop's SYNC
  // carries the CiA 301 counter 1 + (k mod 240); the native fault injections above do not apply.
  sim::drivers::Cia402NodeOptions cia402{};
  // Native drivers, [security] auth = cmac: keyed, the drivers apply a non-stop MotorCommand only when the
  // cycle's CommandMac verifies (hal/protocol/secoc.hpp). Not keyed: the unauthenticated protocol.
  hal::protocol::secoc::CommandAuthenticator auth{};
};

// One row per period: the plant's truth at t_k and what the drivers applied over [t_k, t_k+1).
struct EmulatorRow {
  std::uint64_t k = 0;
  double t_s = 0.0;
  Vec3 q = Vec3::Zero();
  Vec2 v = Vec2::Zero();
  Vec2 y_true_m = Vec2::Zero();
  Vec2 yd_m = Vec2::Zero();
  Vec2 e_m = Vec2::Zero();      // h(q) - y_d(t_k)
  Vec2 u_cmd_V = Vec2::Zero();  // last commanded voltage (mode off -> 0)
  Vec2 u_as_V = Vec2::Zero();   // applied (driver clamp, watchdog, fault, EStop)
  bool pose_sent = false;
  std::uint8_t status_bits_r = 0;
  std::uint8_t status_bits_l = 0;
  bool estop = false;
};

struct EmulatorCounters {
  std::uint64_t syncs = 0;
  std::uint64_t duplicate_syncs = 0;
  std::uint64_t unexpected_syncs = 0;
  std::uint64_t commands = 0;
  std::uint64_t stale_commands = 0;  // lockstep: a command for another step
  std::uint64_t command_timeouts = 0;
  std::uint64_t watchdog_trips = 0;  // periods with a driver's watchdog tripped
  std::uint64_t frames_sent = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t commands_rejected = 0;              // failed the E2E check (bad CRC or sequence): never applied
  std::uint64_t undated_commands = 0;               // real time: no Sync with the command's counter within the watchdog
  std::uint64_t rx_rejected = 0;                    // datagrams / frames the bus rejected (skipped, draining goes on)
  std::uint64_t resets_rejected = 0;                // EStopReset with a repeated counter
  std::uint64_t resets_wrong_nonce = 0;             // EStopReset without the firmware's current challenge nonce
  std::uint64_t syncs_ignored = 0;                  // real time: Syncs out of sequence (repeated, jumped): date nothing
  std::uint64_t command_conflicts = 0;              // two senders on a command id (Driver::conflict): 0 V applied
  std::uint64_t mac_verified = 0;                   // authenticated mode: CommandMac frames that verified
  std::uint64_t mac_rejected = 0;                   // ... that did not (no held pair, other counter, wrong MAC)
  std::uint64_t config_fingerprints = 0;            // ConfigFingerprint slots settled (one frame each)
  std::uint64_t config_fingerprint_mismatches = 0;  // ... whose fingerprint differs from ours
  std::uint64_t config_fingerprint_unexpected = 0;  // frames out of the firmware's slots or extra in one: ignored
  std::uint32_t last_config_fingerprint = 0;        // the last settled slot's fingerprint
  hal::protocol::e2e::Counters e2e[2]{};            // MotorCommand stream of the right / left driver
  hal::protocol::DecodeCounters decode{};
};

class Emulator {
 public:
  Emulator(Plant& plant, const control::Trajectory& trajectory, const EmulatorOptions& options);

  // Runs until done (steps / duration reached), *stop set, or (lockstep) idle timeout.
  // Returns 0 when it finished normally, 1 on an idle timeout or bus error.
  int run(hal::CanBus& bus, hal::Clock& clock, const volatile std::sig_atomic_t* stop);

  [[nodiscard]] const std::vector<EmulatorRow>& rows() const { return rows_; }
  [[nodiscard]] const EmulatorCounters& counters() const { return counters_; }
  // The VESC impersonation (driver_profile vesc), else nullptr.
  [[nodiscard]] const sim::drivers::VescNode* vesc() const { return vesc_ ? &*vesc_ : nullptr; }
  // The CiA 402 impersonation (driver_profile cia402), else nullptr.
  [[nodiscard]] const sim::drivers::Cia402Node* cia402() const { return cia402_ ? &*cia402_ : nullptr; }
  // Called with every row as soon as it is complete (wmr-emulator streams its log through it).
  void set_row_sink(std::function<void(const EmulatorRow&)> sink) { row_sink_ = std::move(sink); }
  // Lockstep: called whenever a wait for the firmware passed with nothing on the bus (~100 ms of silence),
  // e.g. to flush a buffered log while a lost firmware is waited for.
  void set_idle_hook(std::function<void()> hook) { idle_hook_ = std::move(hook); }

 private:
  // The drivers' MotorCommand streams and the Sync stream that dates them (real time) follow a firmware
  // whose counter stepped further than their window allows (a cycle that went out late, then skipped
  // cycles: the step stays ahead of the periods since the last used frame for the rest of the run) after
  // two frames in sequence, once no frame of the stream was used for more than kResyncQuietPeriods periods
  // (e2e::Config::resync_after_quiet_periods; the command watchdog's 100 ms at 50 Hz). A stream that is
  // used every period (the firmware's, beside a replay) is never taken over; with [security] auth = cmac a
  // re-synchronised command still drives only when its CommandMac verifies.
  static constexpr std::uint32_t kResyncQuietPeriods = 5;
  static constexpr hal::protocol::e2e::Config resync_e2e_config() {
    hal::protocol::e2e::Config c;
    c.resync_after_quiet_periods = kResyncQuietPeriods;
    return c;
  }
  struct Driver {
    double cmd_V = 0.0;  // decoded command (mode off -> 0)
    bool cmd_seen = false;
    double last_cmd_t = -1e300;    // emulator time the last accepted command belongs to (its Sync), not its arrival
    std::uint8_t cmd_counter = 0;  // CommandCounter of the last accepted command
    hal::protocol::e2e::Receiver rx{resync_e2e_config()};  // E2E check of this driver's MotorCommand stream
    hal::CanFrame last_used{};                             // the last command frame the E2E check accepted (bytes)
    // A command conflict: a second valid command for an accepted counter with other bytes, or a valid
    // command just behind the reference (the live sender overtaken by a faster one). Two senders on one
    // command id: the driver applies 0 V and reports kFaultCommandConflict for kConflictHoldPeriods.
    bool conflict = false;
    std::uint64_t conflict_period = 0;
    // Authenticated mode: the command that passed E2E, held until its CommandMac verifies.
    bool pending_valid = false;
    hal::CanFrame pending{};
    hal::protocol::MotorCommand pending_cmd{};
  };

  int run_lockstep(hal::CanBus& bus, hal::Clock& clock, const volatile std::sig_atomic_t* stop);
  int run_realtime(hal::CanBus& bus, hal::Clock& clock, const volatile std::sig_atomic_t* stop);
  // Build the frames of one publication at emulator time t (draws one measurement).
  void build_answer(std::uint64_t k, double t, std::vector<hal::CanFrame>& out, EmulatorRow& row);
  void send_all(hal::CanBus& bus, const std::vector<hal::CanFrame>& frames);
  // Handle an incoming command/EStop frame. Returns true for a MotorCommand that passed its E2E check
  // (cmd_out holds it); EStop/EStopReset act here.
  // now_period: the receiver's time in periods (lockstep: k; real time: elapsed periods) for e2e::Receiver.
  bool take(const hal::CanFrame& f, std::uint64_t now_period, hal::protocol::MotorCommand& cmd_out, int& motor_out);
  [[nodiscard]] bool faulted(int driver_index, double t) const;
  // A command conflict of this driver still holds at emulator time t.
  [[nodiscard]] bool conflicted(int driver_index, double t) const;
  [[nodiscard]] std::uint8_t status_bits(int driver_index, double t) const;
  [[nodiscard]] Vec2 applied(double t) const;
  void integrate(double dt, const Vec2& u);
  // The wheel angle a driver's counter reports (counter_inverted: negated).
  [[nodiscard]] double counter_angle_rad(int wheel) const;
  [[nodiscard]] std::array<double, 2> wheel_rates() const;
  // ConfigFingerprint (0x382) at the firmware's cycle c; settle_fingerprint(): the open slot at the end.
  void take_fingerprint(const hal::CanFrame& f, std::uint64_t c);
  void note_fingerprint(FingerprintWatch::Settled s);
  // VESC: a frame from the bus; returns the wheel mask (1 right, 2 left, 3 both) of a command, 0 otherwise.
  unsigned take_vesc(const hal::CanFrame& f);

  Plant& plant_;
  control::Trajectory trajectory_;
  EmulatorOptions options_;
  std::vector<EmulatorRow> rows_;
  EmulatorCounters counters_{};
  FingerprintWatch fp_watch_{};
  Driver drivers_[2]{};
  bool estop_latched_ = false;
  bool estop_sent_ = false;
  bool reset_sent_ = false;
  std::uint8_t pose_counter_ = 0;
  std::function<void(const EmulatorRow&)> row_sink_;
  std::function<void()> idle_hook_;
  std::optional<sim::drivers::VescNode> vesc_;
  std::optional<sim::drivers::Cia402Node> cia402_;
  hal::CanFrame cia402_sync_{};  // lockstep: the SYNC of the current step (the drives check its length)
  // cia402: frames a drive sent in reply to a frame (SDO responses, boot-up): sent at once.
  void take_cia402(hal::CanBus& bus, const hal::CanFrame& f, double t_s, unsigned& rpdo_mask);
  std::uint8_t estop_counter_ = 0;  // E2E alive counters of the EStop / EStopReset frames we send
  std::uint8_t reset_counter_ = 0;
  bool reset_seen_ = false;  // last accepted EStopReset counter (a repeated counter never resets)
  std::uint8_t last_reset_counter_ = 0;
  // Authenticated mode: the last verified freshness value, and the commands a verified MAC released.
  bool have_fv_ = false;
  std::uint64_t last_fv_ = 0;
  bool released_[2]{};
  hal::protocol::MotorCommand released_cmd_[2]{};
  std::uint32_t challenge_nonce_ = 0;  // the firmware's last ResetChallenge nonce (resets must carry it)
  bool have_challenge_ = false;
  hal::protocol::e2e::Receiver estop_rx_{};
  hal::protocol::e2e::Receiver reset_rx_{};
  // Real time: when Sync(c) was last received (emulator time), per counter value c.
  double sync_time_s_[256]{};
  hal::protocol::e2e::Receiver sync_rx_{
      resync_e2e_config()};  // real time: the Sync stream's sequence (only usable Syncs date)
  bool sync_seen_[256]{};
};

// CSV of the rows with 17 significant digits (exact round trip). Columns:
// k,t_s,x0_m,y0_m,phi_rad,v1_mps,v2_radps,y1_true_m,y2_true_m,yd1_m,yd2_m,e1_m,e2_m,u_cmd1_V,u_cmd2_V,
// u_as1_V,u_as2_V,pose_sent,status_r,status_l,estop
[[nodiscard]] bool write_plant_csv(const std::string& path, const std::vector<EmulatorRow>& rows);

// The same CSV written while the emulator runs, buffered as the firmware's log (firmware/runtime/cycle_log.hpp):
// flushed to the kernel after the row of every period whose t_s is >= kFlushEvery_s past the last flush,
// after every row whose status bits, EStop or pose_sent differ from the previous row's (a fault transition
// is on disk at once), whenever fewer than kMaxLineBytes are left in the buffer (stdio never writes out a
// full buffer in the middle of a line) and on flush() / close(). So the file only ever ends at a line
// boundary: a SIGKILL loses at most the last second of rows, never cuts one. One flush is one write(2) of
// ~20 KB at 50 Hz instead of one per period. write()/flush()/close() return false once any write failed.
class PlantCsvStream {
 public:
  static constexpr double kFlushEvery_s = 1.0;  // emulator time between flushes at most
  static constexpr std::size_t kBufferBytes = 64U * 1024U;
  // Longest possible row: k (20 digits), 16 doubles of at most 24 characters (%.17g), 4 small integers,
  // 20 commas and the newline: 20 + 16 * 24 + 1 + 3 + 3 + 1 + 21 = 433 bytes.
  static constexpr std::size_t kMaxLineBytes = 512U;
  static_assert(kBufferBytes >= 2U * kMaxLineBytes);

  PlantCsvStream() = default;
  PlantCsvStream(const PlantCsvStream&) = delete;
  PlantCsvStream& operator=(const PlantCsvStream&) = delete;
  ~PlantCsvStream();
  [[nodiscard]] bool open(const std::string& path);
  bool write(const EmulatorRow& row);
  // Everything written so far to the kernel (e.g. while the emulator waits for a silent firmware).
  bool flush();
  [[nodiscard]] bool close();
  [[nodiscard]] std::uint64_t flushes() const { return flushes_; }

 private:
  std::FILE* f_ = nullptr;
  bool ok_ = false;
  bool have_last_ = false;
  double last_flush_t_s_ = 0.0;
  std::uint8_t last_status_r_ = 0;
  std::uint8_t last_status_l_ = 0;
  bool last_estop_ = false;
  bool last_pose_sent_ = false;
  std::size_t pending_bytes_ = 0;  // written into the buffer since the last flush
  std::uint64_t flushes_ = 0;
  std::vector<char> buffer_;  // the stdio buffer (setvbuf), kBufferBytes
};
// The counters as one JSON object (integers only), e.g. for the fault tests.
// rx_wrong_id_format: the bus's BusCounters::rx_wrong_id_format (our ids in the extended id format, ignored).
[[nodiscard]] bool write_emulator_stats(const std::string& path, const EmulatorCounters& c, bool ok,
                                        std::uint64_t rx_wrong_id_format);

}  // namespace wmr::sim::node
