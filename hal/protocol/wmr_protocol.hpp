// The wmr-sofbc motor-driver wire protocol: encode/decode of every message in hal/protocol/wmr.dbc.
//
// hal/protocol/wmr.dbc is the single source. This header is written by hand as a constexpr table
// (kMessages: id, DLC, and per signal start bit, length, sign, factor = 1/scale, offset, raw min/max);
// tests/hal/protocol_dbc_check.py parses the DBC with canmatrix and fails if any message or signal here
// differs from it, and decodes frames encoded here with canmatrix, comparing the signal values.
//
// All signals are little-endian (Intel) integers; the physical value is raw / scale + offset (scale is an
// integer power of ten, so the quantisation is exactly reproducible: quantize() = decode(encode(x))).
// Typed messages carry physical values in SI units (_V, _m, _rad, _s) and integer counters.
//
// E2E: the safety frames (EStop, EStopReset, MotorCommandR/L, PoseXY, PoseHeading) end in a CRC byte
// (signal E2ECRC, CRC-8 SAE J1850 over the id and the payload, e2e.hpp) that encode() computes and decode()
// checks (kBadCrc); their 8-bit counters are the E2E alive counters, checked per stream by e2e::Receiver.
//
// Firmware rules: no heap, no exceptions, errors are values. Every decoder rejects a wrong id, a wrong
// format (extended id, RTR, error frame), a wrong DLC and an out-of-range value, and counts it in a
// DecodeCounters (counters only grow). Encoders reject non-finite and out-of-range values (the caller
// saturates first: see saturate()).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "hal/can/can_frame.hpp"

namespace wmr::hal::protocol {

// ---------------------------------------------------------------------------------------------------------
// Identifiers and node ids
// ---------------------------------------------------------------------------------------------------------
inline constexpr std::uint32_t kIdEStop = 0x001;
inline constexpr std::uint32_t kIdEStopReset = 0x002;
inline constexpr std::uint32_t kIdSync = 0x080;
inline constexpr std::uint32_t kIdMotorStatusBase = 0x180;   // + motor node id (1 right, 2 left)
inline constexpr std::uint32_t kIdMotorCommandBase = 0x200;  // + motor node id
inline constexpr std::uint32_t kIdPoseXY = 0x300;
inline constexpr std::uint32_t kIdPoseHeading = 0x301;
inline constexpr std::uint32_t kIdControllerStatus = 0x380;
inline constexpr std::uint32_t kIdControllerErrors = 0x381;
inline constexpr std::uint32_t kIdConfigFingerprint = 0x382;  // telemetry, no E2E (firmware/config)
inline constexpr std::uint32_t kIdResetChallenge = 0x383;     // the nonce an EStopReset must carry
inline constexpr std::uint32_t kIdCommandMac = 0x203;         // [security] auth = cmac: the commands' MAC
inline constexpr std::uint32_t kIdHeartbeatBase = 0x700;      // + node id (CANopen NMT heartbeat style)

// Node ids (the n of 0x180+n, 0x200+n, 0x700+n).
enum class NodeId : std::uint8_t {
  kDriverRight = 1,  // u_a row 1
  kDriverLeft = 2,   // u_a row 2
  kLocalisation = 3,
  kFirmware = 4,
};

// Motor drivers are the nodes 1 and 2.
enum class Motor : std::uint8_t { kRight = 1, kLeft = 2 };

enum class MotorMode : std::uint8_t { kOff = 0, kVoltage = 1 };

// CANopen NMT states as used in the heartbeat.
enum class NodeState : std::uint8_t { kBootUp = 0, kStopped = 4, kOperational = 5, kPreOperational = 127 };

enum class EStopReason : std::uint8_t { kOperator = 1, kSupervisor = 2, kDriverFault = 3, kTest = 4 };
inline constexpr std::uint8_t kEStopResetKey = 0xA5;  // EStopReset must carry exactly this key

// Wire values of the supervisor (ControllerStatus). The supervisor maps its own enums onto these.
enum class SupervisorStateWire : std::uint8_t { kInit = 0, kRun = 1, kFault = 2, kEStop = 3 };
enum class FaultReasonWire : std::uint8_t {
  kNone = 0,
  kPoseStale = 1,
  kDriverStatusMissing = 2,
  kHeartbeatMissing = 3,
  kDriverFault = 4,
  kNonFinite = 5,
  kEStop = 6,
  kBusOff = 7,
  kPoseQuality = 8,
  kControllerError = 9,
  kDriverNotOperational = 10,
  kPoseImplausible = 11,
  kPlantLost = 12,
  kAppliedVoltageMismatch = 13,  // MotorStatus.AppliedVoltage differs from the command (N cycles in a row)
  kE2EFailure = 14,              // a run of protected frames failed their E2E check (CRC / sequence)
  kOdometryPolarity = 15,        // wheel odometry: a wheel's counter moves against its command (latched)
};

// MotorStatus fault bits.
inline constexpr std::uint8_t kFaultOvercurrent = 1U << 0U;
inline constexpr std::uint8_t kFaultOvertemperature = 1U << 1U;
inline constexpr std::uint8_t kFaultUndervoltage = 1U << 2U;
inline constexpr std::uint8_t kFaultEncoder = 1U << 3U;
inline constexpr std::uint8_t kFaultInternal = 1U << 4U;
// Two different valid commands for one cycle (a second sender on the command id): the driver applies 0 V.
inline constexpr std::uint8_t kFaultCommandConflict = 1U << 5U;
inline constexpr std::uint8_t kFaultMask = 0x3FU;                 // any of these is a driver fault
inline constexpr std::uint8_t kStatusWatchdogTripped = 1U << 7U;  // informational: no fresh command, 0 V

// ControllerErrors saturation flags.
inline constexpr std::uint8_t kSaturatedRight = 1U << 0U;
inline constexpr std::uint8_t kSaturatedLeft = 1U << 1U;

// ---------------------------------------------------------------------------------------------------------
// The table (mirrors wmr.dbc; checked against it by a test)
// ---------------------------------------------------------------------------------------------------------
struct SignalSpec {
  std::string_view name;
  std::uint8_t start_bit;  // Intel: bit position of the LSB in the little-endian 64-bit payload word
  std::uint8_t length;     // bits, 1..32
  bool is_signed;
  std::int64_t scale;  // physical = raw / scale + offset, i.e. DBC factor = 1/scale
  double offset;
  std::int64_t raw_min;  // DBC [min|max] in raw units
  std::int64_t raw_max;
  std::string_view unit;

  [[nodiscard]] constexpr double factor() const { return 1.0 / static_cast<double>(scale); }
  [[nodiscard]] constexpr double min_physical() const {
    return static_cast<double>(raw_min) / static_cast<double>(scale) + offset;
  }
  [[nodiscard]] constexpr double max_physical() const {
    return static_cast<double>(raw_max) / static_cast<double>(scale) + offset;
  }
};

struct MessageSpec {
  std::string_view name;
  std::uint32_t id;
  std::uint8_t dlc;
  const SignalSpec* signals;
  std::uint8_t signal_count;
  bool e2e = false;  // E2E-protected: the last signal is E2ECRC, the frame's last byte (e2e.hpp)
};

namespace spec {
inline constexpr std::int64_t kI32Min = -2147483648LL;
inline constexpr std::int64_t kI32Max = 2147483647LL;
inline constexpr std::int64_t kI24Min = -(1LL << 23U);
inline constexpr std::int64_t kI24Max = (1LL << 23U) - 1;
inline constexpr std::int64_t kMilli = 1000;           // 1 mV, 1 mm
inline constexpr std::int64_t kTenthMilli = 10000;     // 0.1 mm, 1e-4 rad, 0.1 ms
inline constexpr std::int64_t kMicro = 1000000;        // 1e-6 rad, 1 us
inline constexpr std::int64_t kMaxVoltage_mV = 24000;  // driver saturation |u| <= 24 V (paper Sec. 4)

inline constexpr SignalSpec kEStop[] = {
    {"EStopReason", 0, 8, false, 1, 0.0, 1, 255, ""},
    {"EStopCounter", 8, 8, false, 1, 0.0, 0, 255, ""},
    {"E2ECRC", 16, 8, false, 1, 0.0, 0, 255, ""},
};
inline constexpr SignalSpec kEStopReset[] = {
    {"ResetKey", 0, 8, false, 1, 0.0, 165, 165, ""},
    {"ResetCounter", 8, 8, false, 1, 0.0, 0, 255, ""},
    {"ResetNonce", 16, 32, false, 1, 0.0, 0, 4294967295LL, ""},
    {"E2ECRC", 48, 8, false, 1, 0.0, 0, 255, ""},
};
inline constexpr SignalSpec kSync[] = {{"SyncCounter", 0, 8, false, 1, 0.0, 0, 255, ""}};
inline constexpr SignalSpec kMotorStatus[] = {
    {"EncoderTicks", 0, 32, true, 1, 0.0, kI32Min, kI32Max, "ticks"},
    {"AppliedVoltage", 32, 16, true, kMilli, 0.0, -kMaxVoltage_mV, kMaxVoltage_mV, "V"},
    {"FaultBits", 48, 8, false, 1, 0.0, 0, 255, ""},
    {"StatusCounter", 56, 8, false, 1, 0.0, 0, 255, ""},
};
inline constexpr SignalSpec kMotorCommand[] = {
    {"VoltageCommand", 0, 16, true, kMilli, 0.0, -kMaxVoltage_mV, kMaxVoltage_mV, "V"},
    {"CommandCounter", 16, 8, false, 1, 0.0, 0, 255, ""},
    {"CommandMode", 24, 8, false, 1, 0.0, 0, 1, ""},
    {"E2ECRC", 32, 8, false, 1, 0.0, 0, 255, ""},
};
inline constexpr SignalSpec kPoseXY[] = {
    {"PoseX", 0, 24, true, kTenthMilli, 0.0, kI24Min, kI24Max, "m"},
    {"PoseY", 24, 24, true, kTenthMilli, 0.0, kI24Min, kI24Max, "m"},
    {"PoseCounter", 48, 8, false, 1, 0.0, 0, 255, ""},
    {"E2ECRC", 56, 8, false, 1, 0.0, 0, 255, ""},
};
inline constexpr SignalSpec kPoseHeading[] = {
    {"PosePhi", 0, 32, true, kMicro, 0.0, kI32Min, kI32Max, "rad"},
    {"PoseCounter", 32, 8, false, 1, 0.0, 0, 255, ""},
    {"PoseQuality", 40, 8, false, 1, 0.0, 0, 100, "%"},
    {"E2ECRC", 48, 8, false, 1, 0.0, 0, 255, ""},
};
inline constexpr SignalSpec kControllerStatus[] = {
    {"SupervisorState", 0, 8, false, 1, 0.0, 0, 3, ""},
    {"FaultReason", 8, 8, false, 1, 0.0, 0, 255, ""},
    {"TelemetryCounter", 16, 8, false, 1, 0.0, 0, 255, ""},
    {"MissedCycles", 24, 16, false, 1, 0.0, 0, 65535, ""},
    {"ExecTimeMax", 40, 16, false, kMicro, 0.0, 0, 65535, "s"},
    {"PeriodJitterMax", 56, 8, false, kTenthMilli, 0.0, 0, 255, "s"},
};
inline constexpr SignalSpec kControllerErrors[] = {
    {"ErrorX", 0, 16, true, kMilli, 0.0, -32768, 32767, "m"},
    {"ErrorY", 16, 16, true, kMilli, 0.0, -32768, 32767, "m"},
    {"ErrorPhi", 32, 16, true, kTenthMilli, 0.0, -32768, 32767, "rad"},
    {"TelemetryCounter", 48, 8, false, 1, 0.0, 0, 255, ""},
    {"SaturationFlags", 56, 8, false, 1, 0.0, 0, 3, ""},
};
inline constexpr SignalSpec kHeartbeat[] = {{"NodeState", 0, 8, false, 1, 0.0, 0, 127, ""}};
inline constexpr SignalSpec kConfigFingerprint[] = {
    {"ConfigCrc", 0, 32, false, 1, 0.0, 0, 4294967295LL, ""},
    {"LoopRateHz", 32, 16, false, 1, 0.0, 0, 65535, "Hz"},
};
inline constexpr SignalSpec kCommandMac[] = {
    {"MacCounter", 0, 8, false, 1, 0.0, 0, 255, ""},
    {"CommandMac", 8, 32, false, 1, 0.0, 0, 4294967295LL, ""},
};
inline constexpr SignalSpec kResetChallenge[] = {
    {"ResetNonce", 0, 32, false, 1, 0.0, 0, 4294967295LL, ""},
    {"TelemetryCounter", 32, 8, false, 1, 0.0, 0, 255, ""},
};

template <std::size_t N>
constexpr std::uint8_t count(const SignalSpec (&)[N]) {
  return static_cast<std::uint8_t>(N);
}
}  // namespace spec

inline constexpr std::array<MessageSpec, 18> kMessages = {{
    {"EStop", kIdEStop, 3, spec::kEStop, spec::count(spec::kEStop), true},
    {"EStopReset", kIdEStopReset, 7, spec::kEStopReset, spec::count(spec::kEStopReset), true},
    {"Sync", kIdSync, 1, spec::kSync, spec::count(spec::kSync)},
    {"MotorStatusR", kIdMotorStatusBase + 1, 8, spec::kMotorStatus, spec::count(spec::kMotorStatus)},
    {"MotorStatusL", kIdMotorStatusBase + 2, 8, spec::kMotorStatus, spec::count(spec::kMotorStatus)},
    {"MotorCommandR", kIdMotorCommandBase + 1, 5, spec::kMotorCommand, spec::count(spec::kMotorCommand), true},
    {"MotorCommandL", kIdMotorCommandBase + 2, 5, spec::kMotorCommand, spec::count(spec::kMotorCommand), true},
    {"PoseXY", kIdPoseXY, 8, spec::kPoseXY, spec::count(spec::kPoseXY), true},
    {"PoseHeading", kIdPoseHeading, 7, spec::kPoseHeading, spec::count(spec::kPoseHeading), true},
    {"ControllerStatus", kIdControllerStatus, 8, spec::kControllerStatus, spec::count(spec::kControllerStatus)},
    {"ControllerErrors", kIdControllerErrors, 8, spec::kControllerErrors, spec::count(spec::kControllerErrors)},
    {"ConfigFingerprint", kIdConfigFingerprint, 6, spec::kConfigFingerprint, spec::count(spec::kConfigFingerprint)},
    {"ResetChallenge", kIdResetChallenge, 5, spec::kResetChallenge, spec::count(spec::kResetChallenge)},
    {"CommandMac", kIdCommandMac, 5, spec::kCommandMac, spec::count(spec::kCommandMac)},
    {"HeartbeatDriverR", kIdHeartbeatBase + 1, 1, spec::kHeartbeat, spec::count(spec::kHeartbeat)},
    {"HeartbeatDriverL", kIdHeartbeatBase + 2, 1, spec::kHeartbeat, spec::count(spec::kHeartbeat)},
    {"HeartbeatLocalisation", kIdHeartbeatBase + 3, 1, spec::kHeartbeat, spec::count(spec::kHeartbeat)},
    {"HeartbeatFirmware", kIdHeartbeatBase + 4, 1, spec::kHeartbeat, spec::count(spec::kHeartbeat)},
}};

// The table entry for an id (nullptr if the id is not part of the protocol).
[[nodiscard]] const MessageSpec* find_message(std::uint32_t id);

// ---------------------------------------------------------------------------------------------------------
// Results and counters
// ---------------------------------------------------------------------------------------------------------
enum class CodecStatus : std::uint8_t {
  kOk = 0,
  kWrongId,      // decode: the frame's id is not this message
  kWrongFormat,  // decode: extended id, RTR or error frame
  kWrongDlc,     // decode: DLC differs from the DBC's
  kOutOfRange,   // a signal outside its DBC [min|max]
  kNotFinite,    // encode: NaN or Inf
  kBadCrc,       // decode: an E2E-protected frame whose E2ECRC does not match (e2e.hpp)
};

// Decoder statistics. Counters only grow.
struct DecodeCounters {
  std::uint64_t ok = 0;
  std::uint64_t wrong_id = 0;
  std::uint64_t wrong_format = 0;
  std::uint64_t wrong_dlc = 0;
  std::uint64_t out_of_range = 0;
  std::uint64_t bad_crc = 0;

  [[nodiscard]] std::uint64_t rejected() const { return wrong_id + wrong_format + wrong_dlc + out_of_range + bad_crc; }
  void count(CodecStatus s);
};

// ---------------------------------------------------------------------------------------------------------
// Signal-level primitives (used by the typed codec, the tests and tools)
// ---------------------------------------------------------------------------------------------------------
// Write raw (two's complement truncated to length bits) into the payload at the signal's position.
void put_raw(std::array<std::uint8_t, CanFrame::kMaxDlc>& data, const SignalSpec& s, std::int64_t raw);
// Read the raw value (sign-extended if the signal is signed).
[[nodiscard]] std::int64_t get_raw(const std::array<std::uint8_t, CanFrame::kMaxDlc>& data, const SignalSpec& s);
// Physical -> raw: round to nearest (ties away from zero), then range check.
[[nodiscard]] CodecStatus to_raw(const SignalSpec& s, double physical, std::int64_t& raw);
[[nodiscard]] double to_physical(const SignalSpec& s, std::int64_t raw);
// The value the wire would deliver for physical (the same rounding as encode + decode), and the value
// clamped to the signal's range. Both are exact functions: use them to model the wire's quantisation.
[[nodiscard]] double quantize(const SignalSpec& s, double physical);
[[nodiscard]] double saturate(const SignalSpec& s, double physical);

// Generic frame check for a message of the table: format, id and DLC (does not count).
[[nodiscard]] CodecStatus check_frame(const CanFrame& frame, const MessageSpec& m);

// ---------------------------------------------------------------------------------------------------------
// Typed messages
// ---------------------------------------------------------------------------------------------------------
struct EStop {
  EStopReason reason = EStopReason::kOperator;
  std::uint8_t counter = 0;  // E2E alive counter: +1 per EStop frame the sender sends
};
struct EStopReset {          // carries kEStopResetKey
  std::uint8_t counter = 0;  // E2E alive counter: +1 per EStopReset frame the sender sends
  std::uint32_t nonce = 0;   // the ResetChallenge nonce the firmware publishes while an EStop is latched
};
struct Sync {
  std::uint8_t counter = 0;
};
struct MotorCommand {
  Motor motor = Motor::kRight;
  double voltage_V = 0.0;    // |u| <= 24 V, 1 mV resolution
  std::uint8_t counter = 0;  // cycle k mod 256; also the E2E alive counter
  MotorMode mode = MotorMode::kOff;
};
struct MotorStatus {
  Motor motor = Motor::kRight;
  std::int32_t encoder_ticks = 0;
  double applied_voltage_V = 0.0;  // |u| <= 24 V, 1 mV resolution
  std::uint8_t fault_bits = 0;     // kFault* | kStatusWatchdogTripped
  std::uint8_t counter = 0;
};
struct Heartbeat {
  NodeId node = NodeId::kFirmware;
  NodeState state = NodeState::kBootUp;
};
struct PoseXY {
  double x_m = 0.0;  // 0.1 mm resolution, +-838.8608 m
  double y_m = 0.0;
  std::uint8_t counter = 0;  // pairs PoseXY with PoseHeading; also the E2E alive counter
};
struct PoseHeading {
  double phi_rad = 0.0;          // 1e-6 rad resolution, +-2147 rad, continuous (not wrapped)
  std::uint8_t counter = 0;      // E2E alive counter
  std::uint8_t quality_pct = 0;  // 0 = no fix, 1..100
};
struct ControllerStatus {
  SupervisorStateWire state = SupervisorStateWire::kInit;
  FaultReasonWire reason = FaultReasonWire::kNone;  // any 0..255 decodes; unknown values are kept
  std::uint8_t counter = 0;
  std::uint16_t missed_cycles = 0;   // saturating
  double exec_time_max_s = 0.0;      // 1 us resolution, <= 65.535 ms
  double period_jitter_max_s = 0.0;  // 0.1 ms resolution, <= 25.5 ms
};
struct ControllerErrors {
  double error_x_m = 0.0;  // 1 mm resolution, +-32.767 m
  double error_y_m = 0.0;
  double error_phi_rad = 0.0;  // 1e-4 rad resolution, +-3.2767 rad
  std::uint8_t counter = 0;
  std::uint8_t saturation_flags = 0;  // kSaturatedRight | kSaturatedLeft
};

// The firmware's configuration fingerprint (firmware/config: CRC-32 of the effective values) and loop rate,
// sent by the loop at cycle 0 and every kConfigFingerprintEveryCycles; the emulator and the replay compare it.
struct ConfigFingerprint {
  std::uint32_t crc = 0;
  std::uint16_t rate_hz = 0;
};

// The firmware's EStop challenge: while an EStop is latched, every cycle, the nonce an EStopReset must
// carry to reset it. A fresh nonce for every latch and after every accepted reset: a recorded reset is
// worthless. Telemetry, no E2E (a forged challenge changes nothing in the firmware).
// [security] auth = cmac (hal/protocol/secoc.hpp): after the two MotorCommands of cycle k, the truncated
// CMAC-AES128 over both and the freshness value k; counter = CommandCounter (k mod 256).
struct CommandMac {
  std::uint8_t counter = 0;
  std::uint32_t mac = 0;
};

struct ResetChallenge {
  std::uint32_t nonce = 0;
  std::uint8_t counter = 0;  // TelemetryCounter: k mod 256
};

// encode(): fills every field of out (id, dlc, data, flags; timestamp 0). On error out is unspecified.
[[nodiscard]] CodecStatus encode(const EStop& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const EStopReset& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const Sync& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const MotorCommand& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const MotorStatus& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const Heartbeat& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const PoseXY& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const PoseHeading& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const ControllerStatus& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const ControllerErrors& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const ConfigFingerprint& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const ResetChallenge& m, CanFrame& out);
[[nodiscard]] CodecStatus encode(const CommandMac& m, CanFrame& out);

// decode(): on kOk writes out (motor / node taken from the id); otherwise out is untouched. Every call
// is counted in counters (ok or the rejection reason).
[[nodiscard]] CodecStatus decode(const CanFrame& f, EStop& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, EStopReset& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, Sync& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, MotorCommand& out, DecodeCounters& counters);  // 0x201/0x202
[[nodiscard]] CodecStatus decode(const CanFrame& f, MotorStatus& out, DecodeCounters& counters);   // 0x181/0x182
[[nodiscard]] CodecStatus decode(const CanFrame& f, Heartbeat& out, DecodeCounters& counters);     // 0x701..0x704
[[nodiscard]] CodecStatus decode(const CanFrame& f, PoseXY& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, PoseHeading& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, ControllerStatus& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, ControllerErrors& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, ConfigFingerprint& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, ResetChallenge& out, DecodeCounters& counters);
[[nodiscard]] CodecStatus decode(const CanFrame& f, CommandMac& out, DecodeCounters& counters);

// Dispatch helper: which typed message a frame claims to be by its id (format/DLC not checked).
enum class MessageKind : std::uint8_t {
  kUnknown = 0,
  kEStop,
  kEStopReset,
  kSync,
  kMotorStatus,
  kMotorCommand,
  kPoseXY,
  kPoseHeading,
  kControllerStatus,
  kControllerErrors,
  kHeartbeat,
  kConfigFingerprint,
  kResetChallenge,
  kCommandMac,
};
[[nodiscard]] MessageKind classify(const CanFrame& f);

// Ids of the messages a node receives, for kernel filters (SocketCAN) and user-space filtering.
inline constexpr std::array<std::uint32_t, 9> kFirmwareRxIds = {
    kIdEStop,       kIdEStopReset,        kIdMotorStatusBase + 1, kIdMotorStatusBase + 2, kIdPoseXY,
    kIdPoseHeading, kIdHeartbeatBase + 1, kIdHeartbeatBase + 2,   kIdHeartbeatBase + 3};
inline constexpr std::array<std::uint32_t, 9> kEmulatorRxIds = {kIdEStop,
                                                                kIdEStopReset,
                                                                kIdSync,
                                                                kIdMotorCommandBase + 1,
                                                                kIdMotorCommandBase + 2,
                                                                kIdHeartbeatBase + 4,
                                                                kIdConfigFingerprint,
                                                                kIdResetChallenge,
                                                                kIdCommandMac};

}  // namespace wmr::hal::protocol
