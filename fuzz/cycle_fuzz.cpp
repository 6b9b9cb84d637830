// libFuzzer harness for the bus side of the firmware: the hal/protocol decoders and
// runtime::FirmwareCycle::process (firmware/runtime/firmware_cycle.hpp) on arbitrary frame sequences.
//
// The input is a small program: one configuration byte, then operations, each an opcode byte and its
// operand bytes (missing bytes read as 0). Most operations build a frame THROUGH THE PROTOCOL'S ENCODERS
// from fuzz-chosen field values (so a well-formed pose pair, driver status or heartbeat is reached with a
// few bytes, and the harness follows the wire format when it changes, e.g. an end-to-end CRC and alive
// counter added inside encode()); kRawFrame sends arbitrary bytes (any id, DLC, flags, payload) and
// kCorrupt flips bits of an encoded frame, for the decoders' rejections.
//
// Properties checked on every cycle of every input (std::abort() on a violation):
//  - every frame goes through every decoder without a crash (ASan/UBSan); a decoded voltage is finite and
//    |u| <= 24 V, decoded poses and headings are finite;
//  - process() returns the two MotorCommand frames (and telemetry), each decodes, |u| <= 24 V and finite,
//    right then left;
//  - not driving (supervisor decision drive_enabled false) -> both commands mode off and exactly 0 V;
//    mode voltage on either command -> drive_enabled; the cycle record agrees with the frames.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>

#include "firmware/runtime/firmware_cycle.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace {

namespace proto = wmr::hal::protocol;
using wmr::hal::CanFrame;
using wmr::runtime::FirmwareCycle;

constexpr double kLimit_V = 24.0;               // driver saturation, the DBC's range (hal/protocol/wmr.dbc)
constexpr std::size_t kMaxFramesPerCycle = 32;  // what one cycle gets at most (the loop's batch)
constexpr std::size_t kMaxCycles = 600;         // bounds the work per input (12 s of robot time)

void check(bool ok) {
  if (!ok) std::abort();
}

// Reads the fuzz bytes in order; past the end every read is 0.
class Bytes {
 public:
  Bytes(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  [[nodiscard]] bool done() const { return i_ >= n_; }
  std::uint8_t u8() { return i_ < n_ ? d_[i_++] : 0; }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8U)); }
  std::int16_t i16() { return static_cast<std::int16_t>(u16()); }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t i_ = 0;
};

enum Op : std::uint8_t {
  kEndCycle = 0,  // run process() on the frames so far; operand: extra cycles skipped (k gaps)
  kPosePair,      // PoseXY + PoseHeading with the same counter (the next one), quality 100
  kPoseXY,        // operands: x, y (i16, 1 cm), counter
  kPoseHeading,   // operands: phi (i16, 1 mrad), counter, quality
  kMotorStatus,   // operands: motor, applied voltage (i16, 1 mV), fault bits, counter
  kHeartbeat,     // operands: node, state
  kEStop,         // operand: reason
  kEStopReset,    // the valid reset (its key and the challenge's nonce)
  kRawFrame,      // operands: id (u16), flags, dlc, 8 payload bytes
  kCorrupt,       // operands: byte index, xor mask: applied to the last frame added
  kHealthyCycle,  // heartbeats + pose pair + both statuses, then kEndCycle: reaches kRun quickly
  kOpCount,
};

struct Harness {
  explicit Harness(const wmr::runtime::CycleConfig& cfg) : cycle(cfg) {}
  FirmwareCycle cycle;
  std::array<CanFrame, kMaxFramesPerCycle> in{};
  std::size_t n_in = 0;
  std::uint64_t k = 0;
  std::size_t cycles = 0;
  std::uint8_t pose_counter = 0;
  std::uint8_t status_counter = 0;
  // Pose of the healthy cycles: near the start of the default trajectory.
  double x_m = 1.0;
  double y_m = 2.0;
  double phi_rad = 0.3;
};

// Every decoder on every frame: no crash, and what a decoder accepts is in its documented range.
void decode_everything(const CanFrame& f) {
  proto::DecodeCounters dc;
  (void)proto::classify(f);
  proto::EStop es;
  (void)proto::decode(f, es, dc);
  proto::EStopReset er;
  (void)proto::decode(f, er, dc);
  proto::Sync sy;
  (void)proto::decode(f, sy, dc);
  proto::MotorCommand mc;
  if (proto::decode(f, mc, dc) == proto::CodecStatus::kOk) {
    check(std::isfinite(mc.voltage_V) && std::fabs(mc.voltage_V) <= kLimit_V);
  }
  proto::MotorStatus ms;
  if (proto::decode(f, ms, dc) == proto::CodecStatus::kOk) {
    check(std::isfinite(ms.applied_voltage_V) && std::fabs(ms.applied_voltage_V) <= kLimit_V);
  }
  proto::Heartbeat hb;
  (void)proto::decode(f, hb, dc);
  proto::PoseXY xy;
  if (proto::decode(f, xy, dc) == proto::CodecStatus::kOk) check(std::isfinite(xy.x_m) && std::isfinite(xy.y_m));
  proto::PoseHeading ph;
  if (proto::decode(f, ph, dc) == proto::CodecStatus::kOk) check(std::isfinite(ph.phi_rad));
  proto::ControllerStatus cs;
  if (proto::decode(f, cs, dc) == proto::CodecStatus::kOk) {
    check(std::isfinite(cs.exec_time_max_s) && std::isfinite(cs.period_jitter_max_s));
  }
  proto::ControllerErrors ce;
  if (proto::decode(f, ce, dc) == proto::CodecStatus::kOk) {
    check(std::isfinite(ce.error_x_m) && std::isfinite(ce.error_y_m) && std::isfinite(ce.error_phi_rad));
  }
}

void add(Harness& h, const CanFrame& f) {
  decode_everything(f);
  if (h.n_in < h.in.size()) h.in[h.n_in++] = f;
}

template <class Msg>
void add_encoded(Harness& h, const Msg& m) {
  CanFrame f;
  // An encoder may refuse out-of-range values (e.g. a voltage beyond the DBC range): nothing is sent.
  if (proto::encode(m, f) == proto::CodecStatus::kOk) add(h, f);
}

// One firmware cycle on the frames gathered so far, and the safety properties of its output.
void end_cycle(Harness& h, std::uint8_t skip) {
  std::array<CanFrame, wmr::runtime::kMaxFramesOut> out{};
  const std::size_t n = h.cycle.process(h.k, std::span<const CanFrame>(h.in.data(), h.n_in), out);
  h.n_in = 0;
  h.k += 1U + (skip & 0x07U);  // real time may skip cycles: k jumps
  ++h.cycles;

  check(n >= 2 && n <= out.size());
  proto::DecodeCounters dc;
  proto::MotorCommand right, left;
  check(proto::decode(out[0], right, dc) == proto::CodecStatus::kOk);
  check(proto::decode(out[1], left, dc) == proto::CodecStatus::kOk);
  check(right.motor == proto::Motor::kRight && left.motor == proto::Motor::kLeft);
  for (const proto::MotorCommand* c : {&right, &left}) {
    check(std::isfinite(c->voltage_V) && std::fabs(c->voltage_V) <= kLimit_V);
  }
  for (std::size_t i = 2; i < n; ++i) decode_everything(out[i]);

  const wmr::runtime::CycleRecord& r = h.cycle.last();
  check(std::isfinite(r.u_cmd_V(0)) && std::isfinite(r.u_cmd_V(1)));
  check(std::fabs(r.u_cmd_V(0)) <= kLimit_V && std::fabs(r.u_cmd_V(1)) <= kLimit_V);
  if (!r.decision.drive_enabled) {
    // Not driving: mode off and exactly 0 V to both drivers.
    check(right.mode == proto::MotorMode::kOff && left.mode == proto::MotorMode::kOff);
    check(right.voltage_V == 0.0 && left.voltage_V == 0.0);
    check(r.mode == proto::MotorMode::kOff && r.u_cmd_V(0) == 0.0 && r.u_cmd_V(1) == 0.0);
  }
  if (right.mode == proto::MotorMode::kVoltage || left.mode == proto::MotorMode::kVoltage) {
    check(r.decision.drive_enabled);
  }
  check(right.mode == left.mode);  // both drivers get the same decision
}

void healthy_cycle(Harness& h) {
  add_encoded(h, proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational});
  add_encoded(h, proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational});
  const std::uint8_t c = h.pose_counter++;
  add_encoded(h, proto::PoseXY{h.x_m, h.y_m, c});
  add_encoded(h, proto::PoseHeading{h.phi_rad, c, 100});
  const std::uint8_t s = h.status_counter++;
  add_encoded(h, proto::MotorStatus{proto::Motor::kRight, 0, 0.0, 0, s});
  add_encoded(h, proto::MotorStatus{proto::Motor::kLeft, 0, 0.0, 0, s});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes b(data, size);
  // Configuration byte: controller kind, telemetry, command limit.
  const std::uint8_t conf = b.u8();
  wmr::runtime::CycleConfig cfg;
  cfg.controller.kind = (conf & 1U) != 0 ? wmr::control::ControllerKind::kOfbc : wmr::control::ControllerKind::kSofbc;
  cfg.telemetry = (conf & 2U) == 0;
  if ((conf & 4U) != 0) cfg.controller.sofbc.command_limit_V = kLimit_V;
  Harness harness(cfg);
  Harness* h = &harness;

  while (!b.done() && h->cycles < kMaxCycles) {
    const std::uint8_t op = static_cast<std::uint8_t>(b.u8() % kOpCount);
    switch (op) {
      case kEndCycle:
        end_cycle(*h, b.u8());
        break;
      case kPosePair: {
        const std::uint8_t c = h->pose_counter++;
        add_encoded(*h, proto::PoseXY{h->x_m, h->y_m, c});
        add_encoded(*h, proto::PoseHeading{h->phi_rad, c, 100});
        break;
      }
      case kPoseXY: {
        h->x_m = 0.01 * b.i16();
        h->y_m = 0.01 * b.i16();
        add_encoded(*h, proto::PoseXY{h->x_m, h->y_m, b.u8()});
        break;
      }
      case kPoseHeading: {
        h->phi_rad = 1e-3 * b.i16();
        const std::uint8_t c = b.u8();
        add_encoded(*h, proto::PoseHeading{h->phi_rad, c, b.u8()});
        break;
      }
      case kMotorStatus: {
        const proto::Motor m = (b.u8() & 1U) != 0 ? proto::Motor::kLeft : proto::Motor::kRight;
        const double applied_V = 1e-3 * b.i16();
        const std::uint8_t bits = b.u8();
        add_encoded(*h, proto::MotorStatus{m, 0, applied_V, bits, b.u8()});
        break;
      }
      case kHeartbeat: {
        const auto node = static_cast<proto::NodeId>(1U + b.u8() % 4U);
        const std::uint8_t s = b.u8();
        const proto::NodeState states[] = {proto::NodeState::kBootUp, proto::NodeState::kStopped,
                                           proto::NodeState::kOperational, proto::NodeState::kPreOperational};
        add_encoded(*h, proto::Heartbeat{node, states[s % 4U]});
        break;
      }
      case kEStop:
        add_encoded(*h, proto::EStop{static_cast<proto::EStopReason>(1U + b.u8() % 4U)});
        break;
      case kEStopReset: {
        // The valid reset answers the firmware's current challenge (none published: nonce 0, rejected).
        proto::ResetChallenge rc;
        add_encoded(*h, proto::EStopReset{0, h->cycle.reset_challenge(rc) ? rc.nonce : 0U});
        break;
      }
      case kRawFrame: {
        CanFrame f;
        const std::uint16_t id = b.u16();
        const std::uint8_t flags = b.u8();
        f.extended = (flags & 1U) != 0;
        f.rtr = (flags & 2U) != 0;
        f.error = (flags & 4U) != 0;
        f.id = f.extended ? (static_cast<std::uint32_t>(id) | (static_cast<std::uint32_t>(flags >> 3U) << 16U))
                          : (id & CanFrame::kStdIdMask);
        f.dlc = static_cast<std::uint8_t>(b.u8() % (CanFrame::kMaxDlc + 1U));
        for (std::uint8_t i = 0; i < CanFrame::kMaxDlc; ++i) {
          const std::uint8_t v = b.u8();
          f.data[i] = i < f.dlc ? v : 0;
        }
        add(*h, f);
        break;
      }
      case kCorrupt: {
        const std::uint8_t idx = b.u8();
        const std::uint8_t mask = b.u8();
        if (h->n_in > 0) {
          CanFrame& f = h->in[h->n_in - 1];
          if (f.dlc > 0) f.data[idx % f.dlc] ^= mask;
          decode_everything(f);
        }
        break;
      }
      case kHealthyCycle:
        healthy_cycle(*h);
        end_cycle(*h, 0);
        break;
      default:
        break;
    }
  }
  if (h->n_in > 0) end_cycle(*h, 0);  // the frames still pending make one last cycle
  // WMR_FUZZ_VERBOSE=1: how deep an input got (to check that the seeds reach driving, faults, e-stops).
  static const bool verbose = std::getenv("WMR_FUZZ_VERBOSE") != nullptr;
  if (verbose) {
    const wmr::runtime::CycleCounters& c = h->cycle.counters();
    std::fprintf(
        stderr, "cycle_fuzz: cycles %zu pose_pairs %llu driving %llu estops %llu resets %llu faults %u rejected %llu\n",
        h->cycles, static_cast<unsigned long long>(c.pose_pairs), static_cast<unsigned long long>(c.commands_enabled),
        static_cast<unsigned long long>(c.estops), static_cast<unsigned long long>(c.resets),
        h->cycle.supervisor().fault_entries(), static_cast<unsigned long long>(c.decode.rejected()));
  }
  return 0;
}
