// wmr-bus-pingpong: the bus's own share of a lockstep HIL cycle.
//
//   wmr-bus-pingpong --role plant      [--bus SPEC] [--cycles N] [--spin-us N] [--timeout-ms N]
//                                      [--startup-timeout-ms N] &
//   wmr-bus-pingpong --role controller [same options] [--no-telemetry]
//
// Two processes exchange exactly the frames of a native lockstep cycle of wmr-firmware and wmr-emulator,
// with the same bus code, and nothing else: no controller, no plant, no log. So the controller's wall time
// per cycle is the floor that the bus (kernel, system calls, wake-ups) puts under any lockstep run on this
// machine; bench/hil_ratio.py prints it beside the real lockstep run and the in-process simulation.
//
// What is the same as the programs (firmware/runtime/runtime_loop.cpp, sim/node/emulator_node.cpp):
//  - the bus: hal::open_bus() with the programs' receive id lists (kFirmwareRxIds / kEmulatorRxIds), so
//    the UDP bus's kernel echo and id filters drop what they drop there;
//  - the frames, real wmr.dbc encodings in the programs' order and batches. Controller, cycle k: one
//    send_batch of MotorCommand R, MotorCommand L, ControllerStatus, ControllerErrors, Heartbeat (every
//    kHeartbeatEvery cycles), Sync(k+1). Plant, on Sync(k): one send_batch of Heartbeat R, L, localisation
//    (every kHeartbeatEvery cycles), PoseXY, PoseHeading, MotorStatus R, MotorStatus L;
//  - the waits: hal::receive_spin_then_wait() with the programs' default spin (hal::kLockstepSpinDefault_us);
//    the controller's answer is complete with both poses and both statuses of counter k, the plant's step
//    with both commands of k and then Sync(k+1).
// --no-telemetry: the controller leaves out ControllerStatus and ControllerErrors, as wmr-firmware
// --no-telemetry (in a real run they go out while the emulator integrates, mostly off the critical path).
// Not modelled: ConfigFingerprint (every 250 cycles, only with a configuration file), the driver profiles
// other than native.
//
// Output (controller, stdout, one JSON object): {"cycles":N,"wall_s":...,"us_per_cycle":...,
// "lockstep_timeouts":0,...}. Exit status: 0 done, 1 a wait timed out or the bus failed, 2 usage
// (every number strictly parsed; the bad option named); 1 also when the result cannot be written to stdout.
// On a timeout wall_s / us_per_cycle cover the answered cycles only (up to the last complete answer).
// No signal handler: SIGINT / SIGTERM end a role at once by the signal, without JSON; its partner then ends
// with status 1 after its --timeout-ms. Timing only: nothing here is a pass/fail test.
#include <array>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <span>

#include "firmware/runtime/runtime_loop.hpp"
#include "hal/can/bus_factory.hpp"
#include "hal/can/spin_wait.hpp"
#include "hal/clock/clock.hpp"
#include "hal/protocol/wmr_protocol.hpp"
#include "hal/util/strict_number.hpp"

namespace {

namespace hal = wmr::hal;
namespace proto = wmr::hal::protocol;

constexpr const char* kProg = "wmr-bus-pingpong";
constexpr std::uint64_t kHeartbeatEvery = wmr::runtime::kHeartbeatEveryCycles;  // as both programs (100 ms)
constexpr long long kMaxCycles = 10'000'000;
constexpr long long kDefaultCycles = 20'000;  // Scenario 2 (400 s at 50 Hz)
constexpr long long kMaxTimeoutMs = 600'000;
constexpr long long kDefaultTimeoutMs = 2'000;          // one wait for an answer or a step
constexpr long long kDefaultStartupTimeoutMs = 20'000;  // the first Sync / the first answer
// The controller repeats Sync(0) as often as the firmware's cycle 0 does.
constexpr std::int64_t kStartupRetry_ns = wmr::runtime::LoopOptions{}.startup_retry_ns;
constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::int64_t kNsPerUs = 1'000;
constexpr std::size_t kMaxBatch = 8;
constexpr int kMaxSendRetries = 100;
constexpr std::size_t kMaxLateFrames =
    4096;  // frames read without waiting once a wait's deadline has passed  // back-pressure retries of one batch in a row, as the emulator
// Representative payloads (the values do not change the frames' lengths or the cost of a send).
constexpr double kCommand_V = 3.5;
constexpr double kPose_m = 1.25;
constexpr double kHeading_rad = 0.5;
constexpr std::uint8_t kPoseQuality_pct = 100;

struct Options {
  const char* role = nullptr;
  const char* bus = "udp:";
  long long cycles = kDefaultCycles;
  long long spin_us = hal::kLockstepSpinDefault_us;
  long long timeout_ms = kDefaultTimeoutMs;
  long long startup_timeout_ms = kDefaultStartupTimeoutMs;
  bool telemetry = true;
};

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: %s --role controller|plant [--bus SPEC] [--cycles N] [--spin-us N] [--timeout-ms N]\n"
               "                        [--startup-timeout-ms N] [--no-telemetry]\n"
               "  --bus SPEC       default udp: (python-can's group 239.74.163.2:43113); SPEC: %s\n"
               "  --cycles N       lockstep cycles, 1..%lld (default %lld)\n"
               "  --spin-us N      busy-poll before each blocking wait, 0..%lld us (default %lld, as the programs)\n"
               "  --timeout-ms N   longest wait for one answer or step, 1..%lld ms (default %lld)\n"
               "  --startup-timeout-ms N  longest wait for the partner at start, 1..%lld ms (default %lld)\n"
               "  --no-telemetry   controller: no ControllerStatus / ControllerErrors (wmr-firmware --no-telemetry)\n",
               kProg, hal::kBusSpecHelp, kMaxCycles, kDefaultCycles,
               static_cast<long long>(hal::kMaxLockstepSpin_ns / kNsPerUs), hal::kLockstepSpinDefault_us, kMaxTimeoutMs,
               kDefaultTimeoutMs, kMaxTimeoutMs, kDefaultStartupTimeoutMs);
}

// One batch of frames, encoded in order; an encoding failure is a bug of this tool (exit 1).
class Batch {
 public:
  template <typename M>
  bool add(const M& m) {
    if (n_ >= frames_.size() || proto::encode(m, frames_[n_]) != proto::CodecStatus::kOk) return false;
    ++n_;
    return true;
  }
  // All frames, in order; back-pressure (kWouldBlock) is retried up to kMaxSendRetries times in a row.
  [[nodiscard]] bool send(hal::CanBus& bus) const {
    std::size_t done = 0;
    int retries = 0;
    while (done < n_) {
      std::size_t sent = 0;
      const hal::SendResult r = bus.send_batch(std::span<const hal::CanFrame>(frames_.data() + done, n_ - done), sent);
      done += sent;
      if (sent > 0) retries = 0;
      if (r == hal::SendResult::kError || (r == hal::SendResult::kWouldBlock && ++retries > kMaxSendRetries)) {
        std::fprintf(stderr, "%s: send failed (%s)\n", kProg,
                     r == hal::SendResult::kError ? "error" : "no buffer space");
        return false;
      }
    }
    return true;
  }

 private:
  std::array<hal::CanFrame, kMaxBatch> frames_{};
  std::size_t n_ = 0;
};

std::uint8_t counter8(std::uint64_t k) { return static_cast<std::uint8_t>(k & 0xFFU); }

// Frames of the controller's cycle k (the firmware's lockstep batch).
bool controller_batch(std::uint64_t k, bool telemetry, Batch& b) {
  const std::uint8_t c = counter8(k);
  bool ok = b.add(proto::MotorCommand{proto::Motor::kRight, kCommand_V, c, proto::MotorMode::kVoltage}) &&
            b.add(proto::MotorCommand{proto::Motor::kLeft, -kCommand_V, c, proto::MotorMode::kVoltage});
  proto::ControllerStatus st;
  st.counter = c;
  proto::ControllerErrors er;
  er.counter = c;
  if (telemetry) ok = ok && b.add(st) && b.add(er);
  if (k % kHeartbeatEvery == 0)
    ok = ok && b.add(proto::Heartbeat{proto::NodeId::kFirmware, proto::NodeState::kOperational});
  return ok && b.add(proto::Sync{counter8(k + 1)});
}

// Frames of the plant's answer to Sync(k) (the emulator's lockstep answer, native drivers).
bool plant_batch(std::uint64_t k, Batch& b) {
  const std::uint8_t c = counter8(k);
  bool ok = true;
  if (k % kHeartbeatEvery == 0) {
    ok = b.add(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}) &&
         b.add(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}) &&
         b.add(proto::Heartbeat{proto::NodeId::kLocalisation, proto::NodeState::kOperational});
  }
  return ok && b.add(proto::PoseXY{kPose_m, -kPose_m, c}) &&
         b.add(proto::PoseHeading{kHeading_rad, c, kPoseQuality_pct}) &&
         b.add(proto::MotorStatus{proto::Motor::kRight, static_cast<std::int32_t>(k), kCommand_V, 0, c}) &&
         b.add(proto::MotorStatus{proto::Motor::kLeft, -static_cast<std::int32_t>(k), -kCommand_V, 0, c});
}

struct Counts {
  std::uint64_t frames_in = 0;
  std::uint64_t rejected = 0;
  std::uint64_t timeouts = 0;
};

// Bits of an answer: the controller waits for kAnswerComplete, the plant for kCommandsComplete, then a Sync.
constexpr unsigned kPoseXYBit = 1U, kPoseHeadingBit = 2U, kStatusRBit = 4U, kStatusLBit = 8U;
constexpr unsigned kAnswerComplete = kPoseXYBit | kPoseHeadingBit | kStatusRBit | kStatusLBit;
constexpr unsigned kCommandRBit = 1U, kCommandLBit = 2U;
constexpr unsigned kCommandsComplete = kCommandRBit | kCommandLBit;

unsigned answer_bits(const hal::CanFrame& f, std::uint8_t c, proto::DecodeCounters& dc) {
  switch (proto::classify(f)) {
    case proto::MessageKind::kPoseXY: {
      proto::PoseXY m;
      return proto::decode(f, m, dc) == proto::CodecStatus::kOk && m.counter == c ? kPoseXYBit : 0U;
    }
    case proto::MessageKind::kPoseHeading: {
      proto::PoseHeading m;
      return proto::decode(f, m, dc) == proto::CodecStatus::kOk && m.counter == c ? kPoseHeadingBit : 0U;
    }
    case proto::MessageKind::kMotorStatus: {
      proto::MotorStatus m;
      if (proto::decode(f, m, dc) != proto::CodecStatus::kOk || m.counter != c) return 0U;
      return m.motor == proto::Motor::kRight ? kStatusRBit : kStatusLBit;
    }
    default:
      return 0U;
  }
}

// Waits until `want` is complete; false on timeout or bus error. on_frame(f) returns the frame's bits.
// At the deadline what is already queued still counts (at most kMaxLateFrames reads, no wait), as in
// wmr-firmware's lockstep loop: a process stopped past its deadline finds the answer waiting.
template <typename F>
bool wait_for(hal::CanBus& bus, const hal::Clock& clock, std::int64_t timeout_ns, std::int64_t spin_ns, unsigned want,
              Counts& counts, F&& on_frame) {
  const std::int64_t give_up = clock.now_ns() + timeout_ns;
  unsigned seen = 0;
  std::size_t late_reads = 0;
  hal::CanFrame f;
  while (seen != want) {
    const std::int64_t left = give_up - clock.now_ns();
    if (left <= 0 && late_reads++ >= kMaxLateFrames) return false;
    const hal::ReceiveResult r =
        left > 0 ? hal::receive_spin_then_wait(bus, clock, f, left, spin_ns) : bus.receive(f, 0);
    if (left <= 0 && r == hal::ReceiveResult::kTimeout) return false;  // nothing more queued
    if (r == hal::ReceiveResult::kError) return false;
    if (r == hal::ReceiveResult::kRejected) ++counts.rejected;
    if (r != hal::ReceiveResult::kOk) continue;
    ++counts.frames_in;
    seen |= on_frame(f);
  }
  return true;
}

// What both roles use: the clock, the counters and the options in nanoseconds.
struct Run {
  explicit Run(const Options& o)
      : spin_ns(o.spin_us * kNsPerUs),
        timeout_ns(o.timeout_ms * kNsPerMs),
        startup_ns(o.startup_timeout_ms * kNsPerMs),
        cycles(static_cast<std::uint64_t>(o.cycles)) {}
  hal::SteadyClock clock;
  proto::DecodeCounters dc;
  Counts counts;
  std::int64_t spin_ns;
  std::int64_t timeout_ns;
  std::int64_t startup_ns;
  std::uint64_t cycles;
};

int run_controller(hal::CanBus& bus, const Options& o) {
  Run run(o);
  auto& [clock, dc, counts, spin_ns, timeout_ns, startup_ns, cycles] = run;
  // Start-up: Sync(0) until the plant answers (it may not be listening yet), as the firmware's cycle 0.
  Batch sync0;
  if (!sync0.add(proto::Sync{0})) return 1;
  const std::int64_t startup_give_up = clock.now_ns() + startup_ns;
  bool answered = false;
  while (!answered && clock.now_ns() < startup_give_up) {
    if (!sync0.send(bus)) return 1;
    const std::int64_t left = startup_give_up - clock.now_ns();
    answered = wait_for(bus, clock, left < kStartupRetry_ns ? left : kStartupRetry_ns, spin_ns, kAnswerComplete, counts,
                        [&](const hal::CanFrame& f) { return answer_bits(f, 0, dc); });
  }
  if (!answered) {
    std::fprintf(stderr, "%s: no answer to Sync(0) within %lld ms\n", kProg, o.startup_timeout_ms);
    return 1;
  }
  // Timed from the first answer on, as the cycles of a lockstep run.
  const std::int64_t t0 = clock.now_ns();
  std::int64_t t_last = t0;  // the last complete answer: a timed-out wait is not part of the cycles' time
  std::uint64_t k = 0;
  for (; k + 1 < cycles; ++k) {
    Batch b;
    if (!controller_batch(k, o.telemetry, b) || !b.send(bus)) return 1;
    const std::uint8_t c = counter8(k + 1);
    if (!wait_for(bus, clock, timeout_ns, spin_ns, kAnswerComplete, counts,
                  [&](const hal::CanFrame& f) { return answer_bits(f, c, dc); })) {
      std::fprintf(stderr, "%s: controller: no complete answer of cycle %" PRIu64 " in time\n", kProg, k + 1);
      ++counts.timeouts;
      break;
    }
    t_last = clock.now_ns();
  }
  const std::int64_t wall_ns = t_last - t0;
  const std::uint64_t done = k;  // answered cycles after the first
  // The plant stops after its last step; a last Sync tells it the run is over (its step loop ends on it).
  // Sent before the result is written, so that a failed write (or SIGPIPE) never leaves the plant waiting.
  Batch last;
  const bool sent_last = controller_batch(k, o.telemetry, last) && last.send(bus);
  std::printf("{\"role\":\"controller\",\"cycles\":%" PRIu64
              ",\"wall_s\":%.6f,\"us_per_cycle\":%.3f,"
              "\"frames_in\":%" PRIu64 ",\"rejected\":%" PRIu64 ",\"lockstep_timeouts\":%" PRIu64
              ",\"spin_us\":%lld,"
              "\"telemetry\":%s}\n",
              done + 1, static_cast<double>(wall_ns) * 1e-9,
              done > 0 ? static_cast<double>(wall_ns) / static_cast<double>(kNsPerUs) / static_cast<double>(done) : 0.0,
              counts.frames_in, counts.rejected, counts.timeouts, o.spin_us, o.telemetry ? "true" : "false");
  if (std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {  // e.g. >/dev/full, stdout closed: no result
    std::fprintf(stderr, "%s: cannot write the result to stdout\n", kProg);
    return 1;
  }
  return counts.timeouts == 0 && sent_last ? 0 : 1;
}

int run_plant(hal::CanBus& bus, const Options& o) {
  Run run(o);
  auto& [clock, dc, counts, spin_ns, timeout_ns, startup_ns, cycles] = run;
  auto sync_bit = [&](const hal::CanFrame& f, std::uint8_t c) -> unsigned {
    if (proto::classify(f) != proto::MessageKind::kSync) return 0U;
    proto::Sync s;
    return proto::decode(f, s, dc) == proto::CodecStatus::kOk && s.counter == c ? 1U : 0U;
  };
  // Sync(0), repeated by the controller until answered: answer each one until the first commands arrive.
  if (!wait_for(bus, clock, startup_ns, spin_ns, 1U, counts, [&](const hal::CanFrame& f) { return sync_bit(f, 0); })) {
    std::fprintf(stderr, "%s: no Sync(0) within %lld ms\n", kProg, o.startup_timeout_ms);
    return 1;
  }
  std::uint64_t k = 0;
  while (k < cycles) {
    Batch b;
    if (!plant_batch(k, b) || !b.send(bus)) return 1;
    const std::uint8_t c = counter8(k);
    bool repeat = false;  // Sync(0) again: the controller had not heard the first answer; answer it again
    auto commands = [&](const hal::CanFrame& f) -> unsigned {
      if (k == 0 && sync_bit(f, 0) != 0U) {
        repeat = true;
        return kCommandsComplete;
      }
      if (proto::classify(f) != proto::MessageKind::kMotorCommand) return 0U;
      proto::MotorCommand m;
      if (proto::decode(f, m, dc) != proto::CodecStatus::kOk || m.counter != c) return 0U;
      return m.motor == proto::Motor::kRight ? kCommandRBit : kCommandLBit;
    };
    if (!wait_for(bus, clock, k == 0 ? startup_ns : timeout_ns, spin_ns, kCommandsComplete, counts, commands)) {
      std::fprintf(stderr, "%s: plant: no commands of cycle %" PRIu64 " in time\n", kProg, k);
      return 1;
    }
    if (repeat) continue;
    const std::uint8_t next = counter8(k + 1);
    if (!wait_for(bus, clock, timeout_ns, spin_ns, 1U, counts,
                  [&](const hal::CanFrame& f) { return sync_bit(f, next); })) {
      std::fprintf(stderr, "%s: plant: no Sync of cycle %" PRIu64 " in time\n", kProg, k + 1);
      return 1;
    }
    ++k;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    bool ok = true;
    if (std::strcmp(a, "--role") == 0) {
      o.role = value();
      ok = o.role != nullptr && (std::strcmp(o.role, "controller") == 0 || std::strcmp(o.role, "plant") == 0);
      if (!ok) std::fprintf(stderr, "%s: --role: expected controller or plant\n", kProg);
    } else if (std::strcmp(a, "--bus") == 0) {
      o.bus = value();
      ok = o.bus != nullptr;
      if (!ok) std::fprintf(stderr, "%s: --bus: missing value\n", kProg);
    } else if (std::strcmp(a, "--cycles") == 0) {
      ok = wmr::util::take_int(kProg, a, value(), 1, kMaxCycles, o.cycles);
    } else if (std::strcmp(a, "--spin-us") == 0) {
      ok = wmr::util::take_int(kProg, a, value(), 0, hal::kMaxLockstepSpin_ns / kNsPerUs, o.spin_us);
    } else if (std::strcmp(a, "--timeout-ms") == 0) {
      ok = wmr::util::take_int(kProg, a, value(), 1, kMaxTimeoutMs, o.timeout_ms);
    } else if (std::strcmp(a, "--startup-timeout-ms") == 0) {
      ok = wmr::util::take_int(kProg, a, value(), 1, kMaxTimeoutMs, o.startup_timeout_ms);
    } else if (std::strcmp(a, "--no-telemetry") == 0) {
      o.telemetry = false;
    } else if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "%s: unknown option '%s'\n", kProg, a);
      ok = false;
    }
    if (!ok) return 2;
  }
  if (o.role == nullptr) {
    usage(stderr);
    return 2;
  }
  const bool controller = std::strcmp(o.role, "controller") == 0;
  static hal::BusStorage storage;
  hal::BusOptions bo;
  bo.rx_ids = controller ? std::span<const std::uint32_t>(proto::kFirmwareRxIds)
                         : std::span<const std::uint32_t>(proto::kEmulatorRxIds);
  const hal::OpenStatus os = hal::open_bus(o.bus, storage, bo);
  if (os != hal::OpenStatus::kOk || storage.bus() == nullptr) {
    std::fprintf(stderr, "%s: cannot open bus %s: %s\n", kProg, o.bus, hal::to_string(os));
    return 1;
  }
  return controller ? run_controller(*storage.bus(), o) : run_plant(*storage.bus(), o);
}
