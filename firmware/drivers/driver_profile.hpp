// The driver-profile seam: how the firmware talks to its two motor drivers.
//
// The controller and the supervisor are protocol-free: the controller produces u_a (V) for the right and
// the left wheel, the supervisor decides "drive or not". A PROFILE turns that into CAN frames for one
// family of real drivers, decodes their feedback into per-wheel health, and runs their start-up and
// shut-down sequences. FirmwareCycle (firmware/runtime/firmware_cycle.*) keeps everything that is not about
// the drivers: poses (PoseXY/PoseHeading), EStop/EStopReset, localisation heartbeats, telemetry.
//
// Profiles (one class per profile, one file each, firmware/drivers/):
//   native   (native_profile.*)  the project's own protocol, hal/protocol/wmr.dbc: MotorCommand 0x201/0x202,
//                                MotorStatus 0x181/0x182, driver heartbeats 0x701/0x702.
//   vesc     (vesc_profile.*)    VESC CAN: 29-bit ids, SET_DUTY, STATUS/STATUS_4/STATUS_5 (hal/protocol/vesc.dbc).
//   cia402   (cia402_profile.*)  CANopen CiA 301/402.
//
// CONTRACT: the concept DriverProfile below states what every profile class P provides; driver_set.hpp
// checks it with one static_assert per profile. No virtual functions: DriverSet holds the configured profile
// alone in a std::variant and dispatches with a switch on its kind (no default: -Wswitch names a missing
// profile). What each member does:
//
//   using Params = PParams;  explicit P(const Params& params);
//   // Every received frame that FirmwareCycle did not take itself (poses, EStop, reset, localisation /
//   // firmware heartbeats), in arrival order. Returns true when the frame belongs to the profile (decoded
//   // or rejected by its decoder: counted in DriverCounters / the shared DecodeCounters); false when it is
//   // not the profile's (FirmwareCycle counts it in frames_unknown). Never fails, never blocks.
//   bool take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode);
//   // This cycle's command frames for cmd (the supervisor's decision is cmd.enable; cmd.u_V is already
//   // saturated to +-24 V and rounded to 1 mV by FirmwareCycle, 0 when !enable). Also the place where
//   // start-up sequences run (NMT, SDO, state machines): until ready() the frames emitted are the
//   // start-up's, and the supervisor does not drive. Writes at most out.size() frames; returns how many.
//   // A frame that does not fit is counted in DriverCounters::frames_truncated (never written out of bounds).
//   std::size_t emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out);
//   // Health of wheel i (0 right, 1 left) in cycle k, after this cycle's take()s (see WheelHealth).
//   WheelHealth health(std::size_t wheel, std::uint64_t k) const;
//   // Start-up done: the drivers accept commands. The supervisor reports driver_not_operational until then.
//   bool ready() const;
//   // Lockstep: which part of the answer to Sync(k) the frame f completes (bit i = wheel i's last frame
//   // of the answer). The loop waits until (bits seen) == answer_mask(). Pure (const): called by the loop
//   // while it receives, before the frames go to take().
//   unsigned answer_bits(const hal::CanFrame& f, std::uint64_t k) const;
//   unsigned answer_mask() const;
//   // Every way out of the firmware: the frames that command both motors off (mode off / coast / disable
//   // operation + NMT stop ...). k: the cycle the loop stopped at. Returns the frame count (<= out.size()).
//   std::size_t shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const;
//   // A stale limit of the profile's own (cycles), or `fallback` (the supervisor's status_stale_cycles).
//   std::uint32_t status_stale_cycles(std::uint32_t fallback) const;
//   const DriverCounters& counters() const;
//   // What frame f is to this profile with its configured ids (FrameClass): a command to a drive, a
//   // reconfiguration, feedback, or unrelated; which configured drive; whether the profile itself sends it
//   // (emit / shutdown) or decodes it (take returns true). Pure, also for frames no profile would send.
//   FrameClass classify(const hal::CanFrame& f) const;
//   // The same for a drive of this profile with ANY ids (no configuration: the replay guard's question,
//   // "can this frame move or reconfigure some drive of the profile"); wheel is -1, ours false.
//   static FrameClass classify_any(const hal::CanFrame& f);
//
// Robot code rules: no heap, no exceptions, no virtual calls in the cycle; bad input counted and rejected.
// Time is an input: ages come from RxContext (counters in lockstep, receive timestamps in real time), so
// lockstep, real time and replay are deterministic.
//
// Frames per cycle (kMaxDriverFramesOut bounds them; FirmwareCycle adds 2 telemetry frames):
//   native: 2 (MotorCommand R, L); shut-down 2.  vesc: 2 (SET_DUTY R, L; SET_CURRENT 0 when disabled);
//   shut-down 2.  cia402: see cia402_profile.hpp (RPDO R, L per cycle; more during start-up).
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/can/can_frame.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace wmr::drivers {

enum class ProfileKind : std::uint8_t { kNative = 0, kVesc = 1, kCia402 = 2 };

[[nodiscard]] constexpr const char* to_string(ProfileKind k) {
  switch (k) {
    case ProfileKind::kNative:
      return "native";
    case ProfileKind::kVesc:
      return "vesc";
    case ProfileKind::kCia402:
      return "cia402";
  }
  return "unknown";
}

inline constexpr std::size_t kWheels = 2;              // 0 right, 1 left (rows of X1, Eq. 48)
inline constexpr std::size_t kMaxDriverFramesOut = 6;  // frames one emit() may write (start-up included)
inline constexpr std::size_t kMaxShutdownFrames = 6;   // frames one shutdown() may write

// Sentinel age: never seen (as supervisor::SupervisorInputs::kNeverSeen).
inline constexpr std::uint32_t kNeverSeen = 0xFFFFFFFFU;

// What the firmware wants from the drivers this cycle.
struct DriverCommand {
  std::array<double, kWheels> u_V{0.0, 0.0};  // armature voltage u_a (V), |u| <= 24 V, 1 mV steps
  bool enable = false;                        // false: motors off (u_V is then 0)
};

// Per-wheel health in cycle k, as the supervisor consumes it (FirmwareCycle maps it onto SupervisorInputs).
struct WheelHealth {
  std::uint32_t status_age_cycles = kNeverSeen;     // age of the feedback DATA (driver_status_stale)
  std::uint32_t heartbeat_age_cycles = kNeverSeen;  // age of the liveness signal (driver_heartbeat_stale);
                                                    // a profile without heartbeats reports its status age
  bool operational = false;       // the driver is in its operating state (else driver_not_operational)
  bool enabled = false;           // the driver applies commands now (informational)
  std::uint8_t fault_bits = 0;    // supervisor fault bits (supervisor::kDriverFaultMask; bit 7 informational)
  std::uint32_t fault_code = 0;   // the driver's own code (native: fault bits; cia402: EMCY error code)
  bool applied_mismatch = false;  // the driver applies what was not commanded (FaultReason 13)
  bool bus_voltage_valid = false;
  double bus_voltage_V = 0.0;  // V_in reported by the driver
  double applied_V = 0.0;      // what the driver reports as applied (native: AppliedVoltage)
  bool position_valid = false;
  double position_rad = 0.0;  // wheel (motor) position if reported
  bool velocity_valid = false;
  double velocity_radps = 0.0;  // wheel (motor) velocity if reported
};

// How a received frame is dated (FirmwareCycle fills it once per cycle; see firmware_cycle.hpp).
struct RxContext {
  std::uint64_t k = 0;         // this cycle's index
  std::int64_t rx_now_ns = 0;  // drain time on the receive-timestamp clock (0: none)
  std::int64_t period_ns = 20'000'000;
  bool counters_track_k = false;  // lockstep: counters are k mod 256

  // The data cycle index of f (may be negative: older than cycle 0):
  //   receive timestamp and rx_now_ns: k - floor((rx_now - timestamp) / period);
  //   else with counters_track_k and a counter: k - ((k - counter) mod 256);   else k.
  [[nodiscard]] constexpr std::int64_t data_k(const hal::CanFrame& f, bool has_counter, std::uint8_t counter) const {
    const auto kk = static_cast<std::int64_t>(k);
    if (rx_now_ns != 0 && f.timestamp_ns != 0) {
      // A timestamp "in the future" (clock step) is age 0.
      const std::int64_t age_ns = rx_now_ns - f.timestamp_ns;
      return age_ns > 0 && period_ns > 0 ? kk - age_ns / period_ns : kk;
    }
    if (counters_track_k && has_counter) {
      return kk - static_cast<std::int64_t>(static_cast<std::uint8_t>((k - counter) & 0xFFU));
    }
    return kk;
  }
};

// Age in cycle k of data with cycle index seen_k (saturating, never wraps).
[[nodiscard]] constexpr std::uint32_t age_cycles(bool seen, std::int64_t seen_k, std::uint64_t k) {
  if (!seen) return kNeverSeen;
  const auto kk = static_cast<std::int64_t>(k);
  const std::int64_t a = kk >= seen_k ? kk - seen_k : 0;
  return a >= static_cast<std::int64_t>(kNeverSeen) ? kNeverSeen - 1U : static_cast<std::uint32_t>(a);
}

// Counters of a profile (only grow). Fields a profile does not use stay 0.
struct DriverCounters {
  std::uint64_t frames_taken = 0;        // frames the profile took (decoded or rejected by its decoder)
  std::uint64_t frames_foreign_id = 0;   // its frame format but another node / device id (ignored)
  std::uint64_t frames_std_ignored = 0;  // vesc: 11-bit frames that are no native frame FirmwareCycle took
  std::uint64_t frames_rejected = 0;     // its id but a bad payload (DLC, range)
  std::uint64_t frames_emitted = 0;
  std::uint64_t frames_truncated = 0;  // did not fit into the output span
  std::uint64_t applied_checks = 0;    // native: MotorStatus compared with the command of its cycle
  std::uint64_t applied_mismatches = 0;
  std::uint64_t applied_unmatched = 0;  // native: statuses whose counter answers no kept command (compared with all)
  std::uint64_t duty_clamped = 0;       // vesc: commands whose duty hit the configured maximum
  std::uint64_t vin_implausible = 0;    // vesc: STATUS_5 V_in outside the range or stepped too far (unused)
  std::uint64_t startup_steps = 0;      // cia402: start-up frames sent
  std::uint64_t faults = 0;             // transitions into a driver fault (EMCY, fault bits...)
};

// What a frame is to a profile (DriverProfile::classify / classify_any).
enum class FrameRole : std::uint8_t {
  kUnrelated = 0,  // not a frame of the profile's protocol
  kCommand,        // to a drive: moves it or makes it act (voltage / duty / torque command, CiA 301 SYNC)
  kReconfigure,    // to a drive: re-arms it, changes its state, configuration or what keeps it enabled
  kFeedback,       // from a drive: status, answers, emergency, liveness
};

[[nodiscard]] constexpr const char* to_string(FrameRole r) {
  switch (r) {
    case FrameRole::kUnrelated:
      return "unrelated";
    case FrameRole::kCommand:
      return "command";
    case FrameRole::kReconfigure:
      return "reconfiguration";
    case FrameRole::kFeedback:
      return "feedback";
  }
  return "unknown";
}

struct FrameClass {
  FrameRole role = FrameRole::kUnrelated;
  int wheel = -1;              // the configured drive the frame is to / from (0 right, 1 left), else -1
  bool ours = false;           // the configured profile sends it (emit, shutdown) or decodes it (take: true)
  const char* name = nullptr;  // the frame's name (nullptr when unrelated)
};

// Whether a frame of this role can move, re-arm or reconfigure a drive (the replay guard withholds it).
[[nodiscard]] constexpr bool can_actuate(FrameRole r) {
  return r == FrameRole::kCommand || r == FrameRole::kReconfigure;
}

// The contract (see the comment at the top of this file).
template <typename P>
concept DriverProfile = std::constructible_from<P, const typename P::Params&> &&
    requires(P p, const P& cp, const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode,
             std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out, std::size_t wheel,
             std::uint32_t fallback) {
  { p.take(f, ctx, decode) } -> std::same_as<bool>;
  { p.emit(k, cmd, out) } -> std::same_as<std::size_t>;
  { cp.health(wheel, k) } -> std::same_as<WheelHealth>;
  { cp.ready() } -> std::same_as<bool>;
  { cp.answer_bits(f, k) } -> std::same_as<unsigned>;
  { cp.answer_mask() } -> std::same_as<unsigned>;
  { cp.shutdown(k, out) } -> std::same_as<std::size_t>;
  { cp.status_stale_cycles(fallback) } -> std::same_as<std::uint32_t>;
  { cp.counters() } -> std::same_as<const DriverCounters&>;
  { cp.params() } -> std::same_as<const typename P::Params&>;
  { cp.classify(f) } -> std::same_as<FrameClass>;
  { P::classify_any(f) } -> std::same_as<FrameClass>;
};

}  // namespace wmr::drivers
