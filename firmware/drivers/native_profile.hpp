// The native driver profile: the project's own protocol (hal/protocol/wmr.dbc), exactly as the firmware
// spoke it before the driver-profile seam existed (logs and frames bit-identical).
//   out:  MotorCommand R (0x201), L (0x202): voltage mode, 1 mV, CommandCounter = k mod 256, E2E CRC;
//         mode off, 0 V when not enabled. Shut-down: the same pair, mode off, 0 V, counter k.
//   in:   MotorStatus R/L (0x181/0x182): fault bits, AppliedVoltage, encoder ticks, StatusCounter (lockstep:
//         k mod 256, the data's age); Heartbeat 0x701/0x702 (NMT state: operational or not).
// Applied-voltage check (FaultReason 13): MotorStatus with StatusCounter c reports the output under the
// command of cycle c-1; the last kCommandHistory commands are kept to compare with. More than
// kAppliedTolerance_V apart (one 1 mV LSB for the command's and one for the status's rounding) in
// kAppliedMismatchStatuses consecutive statuses of a driver -> applied_mismatch. A status that answers none
// of the kept commands (its counter ahead of every command sent, or too old) is compared with all of them:
// a voltage other than 0 V that none of them commanded is a mismatch too, whatever the counters do.
// Lockstep: the answer to Sync(k) is complete when both MotorStatus with counter k mod 256 arrived.
// Authenticated mode (NativeParams::auth): out also CommandMac, the truncated CMAC of the pair with FV = k
// (hal/protocol/secoc.hpp); the command frames are unchanged. Shut-down stops need no MAC (a stop is
// always obeyed).
#pragma once

#include "firmware/drivers/driver_profile.hpp"
#include "hal/protocol/secoc.hpp"

namespace wmr::drivers {

// 8 cycles (160 ms at 50 Hz): longer than the drivers' 100 ms command watchdog, so a driver that still
// applies a command applies one of these.
inline constexpr std::size_t kCommandHistory = 8;
inline constexpr double kAppliedTolerance_V = 0.002;
inline constexpr std::uint32_t kAppliedMismatchStatuses = 2;

// Ids are those of wmr.dbc. auth ([security] auth = cmac): the program's keyed authenticator (static
// storage, outlives the profile); emit() then appends CommandMac (0x203) after the two MotorCommands.
struct NativeParams {
  const hal::protocol::secoc::CommandAuthenticator* auth = nullptr;
};

class NativeProfile {
 public:
  using Params = NativeParams;
  explicit NativeProfile(const NativeParams& params = NativeParams{}) : params_(params) {}

  bool take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode);
  std::size_t emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out);
  [[nodiscard]] WheelHealth health(std::size_t wheel, std::uint64_t k) const;
  [[nodiscard]] bool ready() const { return true; }
  [[nodiscard]] unsigned answer_bits(const hal::CanFrame& f, std::uint64_t k) const;
  [[nodiscard]] unsigned answer_mask() const { return 3U; }
  std::size_t shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const;
  [[nodiscard]] std::uint32_t status_stale_cycles(std::uint32_t fallback) const { return fallback; }
  [[nodiscard]] const DriverCounters& counters() const { return counters_; }
  [[nodiscard]] const NativeParams& params() const { return params_; }
  // The last MotorStatus EncoderTicks of wheel i (raw, wrapping; valid once health().position_valid).
  [[nodiscard]] std::int32_t encoder_ticks(std::size_t wheel) const { return views_[wheel].ticks; }
  // wmr.dbc's ids are fixed: classify() and classify_any() differ only in wheel / ours. MotorCommandR/L:
  // command; EStopReset: reconfiguration (it re-arms the drivers); MotorStatusR/L and the drivers'
  // heartbeats 0x701/0x702: feedback (a remote frame on a command id: unrelated). CommandMac (0x203) is not
  // classified: it moves nothing by itself.
  [[nodiscard]] FrameClass classify(const hal::CanFrame& f) const;
  [[nodiscard]] static FrameClass classify_any(const hal::CanFrame& f);

 private:
  struct View {
    bool status_seen = false;
    std::int64_t status_k = 0;  // data cycle index (may be negative: older than cycle 0)
    std::uint8_t fault_bits = 0;
    double applied_V = 0.0;
    std::int32_t ticks = 0;
    bool heartbeat_seen = false;
    std::int64_t heartbeat_k = 0;
    hal::protocol::NodeState state = hal::protocol::NodeState::kBootUp;
    std::uint32_t mismatch_run = 0;  // consecutive statuses whose AppliedVoltage differed from the command
  };
  struct CommandSent {
    bool valid = false;
    std::uint8_t counter = 0;                   // CommandCounter (k mod 256)
    std::array<double, kWheels> u_V{0.0, 0.0};  // as on the wire (0 V for mode off)
  };

  void check_applied(std::size_t wheel, const hal::protocol::MotorStatus& m);

  NativeParams params_;
  std::array<View, kWheels> views_{};
  std::array<CommandSent, kCommandHistory> sent_{};
  DriverCounters counters_{};
};

}  // namespace wmr::drivers
