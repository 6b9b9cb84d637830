// wmr_udp_interop_peer: our side of the python-can interop test (udp_interop.sh, label hil).
//   1. opens the bus SPEC (default "udp:239.74.163.2"; "udp_multicast" = python-can's default IPv6 group), writes the frames it is about to send to <expected-file> (one line each:
//      id extended rtr dlc hex), then sends them: every protocol message (typed encoders) plus an
//      extended-id and a remote frame;
//   2. receives python-can's frames and checks them against the formula both sides share:
//      j = 0..49: id 0x100 + j (extended 0x18DA0000 + j when j % 10 == 9), dlc j % 9,
//      data[k] = (7 j + k) & 0xFF; then one CAN FD message (must be rejected and counted) and one
//      error frame (must arrive with the error flag).
// Exit 0 only if everything matched.
#include <cinttypes>
#include <cstdio>
#include <ctime>
#include <vector>

#include "hal/can/bus_factory.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace p = wmr::hal::protocol;
using namespace wmr::hal;

namespace {

constexpr int kPythonFrames = 50;
constexpr std::int64_t kReceiveTimeout_ns = 10'000'000'000LL;

template <typename M>
void add(std::vector<CanFrame>& v, const M& m) {
  CanFrame f;
  if (p::encode(m, f) != p::CodecStatus::kOk) {
    std::fprintf(stderr, "encode failed\n");
    return;
  }
  v.push_back(f);
}

CanFrame python_frame(int j) {
  CanFrame f;
  f.extended = j % 10 == 9;
  f.id = static_cast<std::uint32_t>(f.extended ? 0x18DA0000 + j : 0x100 + j);
  f.dlc = static_cast<std::uint8_t>(j % 9);
  for (int k = 0; k < f.dlc; ++k) f.data[k] = static_cast<std::uint8_t>((7 * j + k) & 0xFF);
  return f;
}

void sleep_ms(int ms) {
  timespec ts{0, ms * 1'000'000L};
  nanosleep(&ts, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: %s <expected-file> [bus spec]\n", argv[0]);
    return 2;
  }
  BusStorage storage;
  const OpenStatus st = open_bus(argc == 3 ? argv[2] : "udp:239.74.163.2", storage);
  if (st != OpenStatus::kOk) {
    std::fprintf(stderr, "open_bus: %s\n", to_string(st));
    return 1;
  }
  CanBus& bus = *storage.bus();

  std::vector<CanFrame> out;
  add(out, p::EStop{p::EStopReason::kOperator});
  add(out, p::EStopReset{});
  add(out, p::Sync{42});
  add(out, p::MotorCommand{p::Motor::kRight, 12.345, 1, p::MotorMode::kVoltage});
  add(out, p::MotorCommand{p::Motor::kLeft, -23.999, 2, p::MotorMode::kVoltage});
  add(out, p::MotorStatus{p::Motor::kRight, -123456, 3.3, p::kStatusWatchdogTripped, 3});
  add(out, p::MotorStatus{p::Motor::kLeft, 2000000000, -0.001, p::kFaultOvercurrent, 4});
  add(out, p::PoseXY{-12.3456, 7.8901, 5});
  add(out, p::PoseHeading{3.141593, 5, 97});
  add(out, p::ControllerStatus{p::SupervisorStateWire::kRun, p::FaultReasonWire::kNone, 6, 2, 0.000345, 0.0012});
  add(out, p::ControllerErrors{0.012, -0.034, 0.0056, 6, p::kSaturatedLeft});
  add(out, p::Heartbeat{p::NodeId::kFirmware, p::NodeState::kOperational});
  CanFrame ext;
  ext.id = 0x1ABCDEF0;
  ext.extended = true;
  ext.dlc = 3;
  ext.data = {0xDE, 0xAD, 0xBE, 0, 0, 0, 0, 0};
  out.push_back(ext);
  CanFrame rtr;
  rtr.id = 0x7FF;
  rtr.rtr = true;
  rtr.dlc = 2;
  out.push_back(rtr);

  std::FILE* ef = std::fopen(argv[1], "w");
  if (ef == nullptr) return 1;
  for (const CanFrame& f : out) {
    std::fprintf(ef, "%" PRIu32 " %d %d %u ", f.id, f.extended ? 1 : 0, f.rtr ? 1 : 0, static_cast<unsigned>(f.dlc));
    for (int k = 0; k < (f.rtr ? 0 : f.dlc); ++k) std::fprintf(ef, "%02x", f.data[k]);
    std::fprintf(ef, "\n");
  }
  std::fclose(ef);

  for (const CanFrame& f : out) {
    if (bus.send(f) != SendResult::kOk) {
      std::fprintf(stderr, "send failed\n");
      return 1;
    }
    sleep_ms(1);
  }
  std::printf("sent %zu frames\n", out.size());

  int got = 0;
  int errors = 0;
  bool error_frame = false;
  while (got < kPythonFrames || !error_frame) {
    CanFrame f;
    const ReceiveResult r = bus.receive(f, kReceiveTimeout_ns);
    if (r == ReceiveResult::kRejected) continue;
    if (r != ReceiveResult::kOk) {
      std::fprintf(stderr, "receive: timeout/error after %d frames (error frame %d)\n", got, error_frame ? 1 : 0);
      return 1;
    }
    if (f.error) {
      error_frame = true;
      continue;
    }
    const CanFrame want = python_frame(got);
    if (!same_content(f, want) || f.timestamp_ns == 0) {
      std::fprintf(stderr, "frame %d: got id %#" PRIx32 " ext %d dlc %u, want id %#" PRIx32 " ext %d dlc %u\n", got,
                   f.id, f.extended ? 1 : 0, static_cast<unsigned>(f.dlc), want.id, want.extended ? 1 : 0,
                   static_cast<unsigned>(want.dlc));
      ++errors;
    }
    ++got;
  }
  const BusCounters& c = bus.counters();
  std::printf("received %d python-can frames, %d mismatches, rx_rejected %" PRIu64
              " (the FD message), error frames %" PRIu64 "\n",
              got, errors, c.rx_rejected, c.error_frames);
  if (c.rx_rejected != 1 || c.error_frames != 1) errors++;
  return errors == 0 ? 0 : 1;
}
