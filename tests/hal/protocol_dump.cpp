// wmr_protocol_dump: prints the C++ protocol table and a set of frames encoded by the typed encoders, for
// tests/hal/protocol_dbc_check.py to compare against wmr.dbc with canmatrix. Host-only test helper.
//   MSG <name> <id> <dlc>
//   SIG <message> <signal> <start> <length> <signed> <factor> <offset> <min> <max> <unit|->
//   FRAME <message> <id> <dlc> <hex payload> <signal>=<raw>:<physical> ...
//   VAL <message> <signal> <value> <name>   (the header's enum values under the DBC's VAL_ names)
#include <cinttypes>
#include <cstdio>
#include <random>

#include "hal/protocol/wmr_protocol.hpp"

namespace p = wmr::hal::protocol;
using wmr::hal::CanFrame;

namespace {

// Builds the typed message of spec m from one physical value per signal and encodes it.
p::CodecStatus encode_from(const p::MessageSpec& m, const double* v, CanFrame& f) {
  const auto u8 = [](double x) { return static_cast<std::uint8_t>(x); };
  switch (p::classify(CanFrame{m.id})) {
    case p::MessageKind::kEStop:
      return p::encode(p::EStop{static_cast<p::EStopReason>(u8(v[0])), u8(v[1])}, f);
    case p::MessageKind::kEStopReset:
      return p::encode(p::EStopReset{u8(v[1]), static_cast<std::uint32_t>(v[2])}, f);
    case p::MessageKind::kSync:
      return p::encode(p::Sync{u8(v[0])}, f);
    case p::MessageKind::kMotorCommand:
      return p::encode(p::MotorCommand{static_cast<p::Motor>(m.id - p::kIdMotorCommandBase), v[0], u8(v[1]),
                                       static_cast<p::MotorMode>(u8(v[2]))},
                       f);
    case p::MessageKind::kMotorStatus:
      return p::encode(p::MotorStatus{static_cast<p::Motor>(m.id - p::kIdMotorStatusBase),
                                      static_cast<std::int32_t>(v[0]), v[1], u8(v[2]), u8(v[3])},
                       f);
    case p::MessageKind::kHeartbeat:
      return p::encode(
          p::Heartbeat{static_cast<p::NodeId>(m.id - p::kIdHeartbeatBase), static_cast<p::NodeState>(u8(v[0]))}, f);
    case p::MessageKind::kPoseXY:
      return p::encode(p::PoseXY{v[0], v[1], u8(v[2])}, f);
    case p::MessageKind::kPoseHeading:
      return p::encode(p::PoseHeading{v[0], u8(v[1]), u8(v[2])}, f);
    case p::MessageKind::kControllerStatus:
      return p::encode(
          p::ControllerStatus{static_cast<p::SupervisorStateWire>(u8(v[0])), static_cast<p::FaultReasonWire>(u8(v[1])),
                              u8(v[2]), static_cast<std::uint16_t>(v[3]), v[4], v[5]},
          f);
    case p::MessageKind::kControllerErrors:
      return p::encode(p::ControllerErrors{v[0], v[1], v[2], u8(v[3]), u8(v[4])}, f);
    case p::MessageKind::kConfigFingerprint:
      return p::encode(p::ConfigFingerprint{static_cast<std::uint32_t>(v[0]), static_cast<std::uint16_t>(v[1])}, f);
    case p::MessageKind::kResetChallenge:
      return p::encode(p::ResetChallenge{static_cast<std::uint32_t>(v[0]), u8(v[1])}, f);
    case p::MessageKind::kCommandMac:
      return p::encode(p::CommandMac{u8(v[0]), static_cast<std::uint32_t>(v[1])}, f);
    case p::MessageKind::kUnknown:
      break;
  }
  return p::CodecStatus::kWrongId;
}

void print_frame(const p::MessageSpec& m, const CanFrame& f) {
  std::printf("FRAME %.*s %" PRIu32 " %u ", static_cast<int>(m.name.size()), m.name.data(), f.id,
              static_cast<unsigned>(f.dlc));
  for (std::uint8_t i = 0; i < f.dlc; ++i) std::printf("%02x", f.data[i]);
  for (std::size_t s = 0; s < m.signal_count; ++s) {
    const p::SignalSpec& sig = m.signals[s];
    const std::int64_t raw = p::get_raw(f.data, sig);
    std::printf(" %.*s=%" PRId64 ":%.17g", static_cast<int>(sig.name.size()), sig.name.data(), raw,
                p::to_physical(sig, raw));
  }
  std::printf("\n");
}

void val(const char* msg, const char* sig, int value, const char* name) {
  std::printf("VAL %s %s %d %s\n", msg, sig, value, name);
}

template <typename E>
int v(E e) {
  return static_cast<int>(e);
}

void print_value_tables() {
  val("EStop", "EStopReason", v(p::EStopReason::kOperator), "Operator");
  val("EStop", "EStopReason", v(p::EStopReason::kSupervisor), "Supervisor");
  val("EStop", "EStopReason", v(p::EStopReason::kDriverFault), "DriverFault");
  val("EStop", "EStopReason", v(p::EStopReason::kTest), "Test");
  for (const char* m : {"MotorCommandR", "MotorCommandL"}) {
    val(m, "CommandMode", v(p::MotorMode::kOff), "Off");
    val(m, "CommandMode", v(p::MotorMode::kVoltage), "Voltage");
  }
  val("ControllerStatus", "SupervisorState", v(p::SupervisorStateWire::kInit), "Init");
  val("ControllerStatus", "SupervisorState", v(p::SupervisorStateWire::kRun), "Run");
  val("ControllerStatus", "SupervisorState", v(p::SupervisorStateWire::kFault), "Fault");
  val("ControllerStatus", "SupervisorState", v(p::SupervisorStateWire::kEStop), "EStop");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kNone), "None");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kPoseStale), "PoseStale");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kDriverStatusMissing), "DriverStatusMissing");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kHeartbeatMissing), "HeartbeatMissing");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kDriverFault), "DriverFault");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kNonFinite), "NonFinite");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kEStop), "EStop");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kBusOff), "BusOff");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kPoseQuality), "PoseQuality");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kControllerError), "ControllerError");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kDriverNotOperational), "DriverNotOperational");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kPoseImplausible), "PoseImplausible");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kPlantLost), "PlantLost");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kAppliedVoltageMismatch), "AppliedVoltageMismatch");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kE2EFailure), "E2EFailure");
  val("ControllerStatus", "FaultReason", v(p::FaultReasonWire::kOdometryPolarity), "OdometryPolarity");
  for (const char* m : {"HeartbeatDriverR", "HeartbeatDriverL", "HeartbeatLocalisation", "HeartbeatFirmware"}) {
    val(m, "NodeState", v(p::NodeState::kBootUp), "BootUp");
    val(m, "NodeState", v(p::NodeState::kStopped), "Stopped");
    val(m, "NodeState", v(p::NodeState::kOperational), "Operational");
    val(m, "NodeState", v(p::NodeState::kPreOperational), "PreOperational");
  }
}

}  // namespace

int main() {
  print_value_tables();
  int failures = 0;
  for (const p::MessageSpec& m : p::kMessages) {
    std::printf("MSG %.*s %" PRIu32 " %u\n", static_cast<int>(m.name.size()), m.name.data(), m.id,
                static_cast<unsigned>(m.dlc));
    for (std::size_t s = 0; s < m.signal_count; ++s) {
      const p::SignalSpec& sig = m.signals[s];
      std::printf("SIG %.*s %.*s %u %u %d %.17g %.17g %.17g %.17g %.*s\n", static_cast<int>(m.name.size()),
                  m.name.data(), static_cast<int>(sig.name.size()), sig.name.data(),
                  static_cast<unsigned>(sig.start_bit), static_cast<unsigned>(sig.length), sig.is_signed ? 1 : 0,
                  sig.factor(), sig.offset, sig.min_physical(), sig.max_physical(),
                  sig.unit.empty() ? 1 : static_cast<int>(sig.unit.size()), sig.unit.empty() ? "-" : sig.unit.data());
    }
  }
  // Per message: all minima, all maxima, and random values inside the ranges (integers for scale 1).
  std::mt19937_64 rng(20261212);
  for (const p::MessageSpec& m : p::kMessages) {
    for (int sample = 0; sample < 40; ++sample) {
      double v[8] = {};
      for (std::size_t s = 0; s < m.signal_count; ++s) {
        const p::SignalSpec& sig = m.signals[s];
        if (sample == 0) {
          v[s] = sig.min_physical();
        } else if (sample == 1) {
          v[s] = sig.max_physical();
        } else {
          std::uniform_int_distribution<std::int64_t> raw(sig.raw_min, sig.raw_max);
          const std::int64_t r = raw(rng);
          // Odd samples: an exact raw value; even samples: a value between two LSBs (exercises rounding).
          const double jitter = (sample % 2 == 0 && r < sig.raw_max) ? 0.37 : 0.0;
          v[s] = (static_cast<double>(r) + jitter) / static_cast<double>(sig.scale) + sig.offset;
          if (sig.scale == 1) v[s] = static_cast<double>(r);
        }
      }
      CanFrame f;
      const p::CodecStatus st = encode_from(m, v, f);
      if (st != p::CodecStatus::kOk) {
        std::fprintf(stderr, "encode %.*s sample %d failed: %d\n", static_cast<int>(m.name.size()), m.name.data(),
                     sample, static_cast<int>(st));
        ++failures;
        continue;
      }
      print_frame(m, f);
    }
  }
  return failures == 0 ? 0 : 1;
}
