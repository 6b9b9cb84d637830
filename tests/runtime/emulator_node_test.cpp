// Unit tests of the emulator node (sim/node/emulator_node) over the loopback bus: the drivers' command
// watchdog in real time (on a manual clock), and the lockstep answer (repeated Sync -> same answer, no
// extra measurement drawn; the answer's content equals the plant's own measurement path).
#include "sim/node/emulator_node.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include "firmware/runtime/pose_wire.hpp"
#include "hal/can/loopback_bus.hpp"
#include "hal/protocol/canopen.hpp"
#include "sim/scenario.hpp"

namespace wmr::sim::node {
namespace {

namespace proto = hal::protocol;

hal::CanFrame enc(const auto& msg) {
  hal::CanFrame f;
  EXPECT_EQ(proto::encode(msg, f), proto::CodecStatus::kOk);
  return f;
}

// Real time: a command held for 100 ms, then the watchdog forces 0 V and sets status bit 7.
TEST(EmulatorNode, RealtimeWatchdogZeroesStaleCommands) {
  hal::LoopbackHub hub;
  hal::LoopbackBus emu_bus(hub);
  hal::LoopbackBus peer(hub);
  ASSERT_EQ(peer.send(enc(proto::Sync{0})), hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 5.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, -3.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);

  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kRealtime;
  o.duration_s = 0.3;
  Emulator emu(plant, control::Trajectory::paper(), o);
  hal::ManualClock clock(0);
  ASSERT_EQ(emu.run(emu_bus, clock, nullptr), 0);
  ASSERT_EQ(emu.rows().size(), 15U);  // publications at 10 ms + j 20 ms
  for (const EmulatorRow& r : emu.rows()) {
    if (r.t_s < 0.1) {
      EXPECT_EQ(r.u_as_V, (Vec2{5.0, -3.0})) << "t " << r.t_s;
      EXPECT_EQ(r.status_bits_r & proto::kStatusWatchdogTripped, 0) << "t " << r.t_s;
    } else if (r.t_s > 0.1 + 1e-9) {
      EXPECT_EQ(r.u_as_V, Vec2::Zero()) << "t " << r.t_s;
      EXPECT_NE(r.status_bits_r & proto::kStatusWatchdogTripped, 0) << "t " << r.t_s;
      EXPECT_NE(r.status_bits_l & proto::kStatusWatchdogTripped, 0) << "t " << r.t_s;
    }
  }
  EXPECT_GT(emu.counters().watchdog_trips, 0U);
  EXPECT_GT(plant.state().t_s, 0.29);
}

// Receives frames until MotorStatus left (the last frame of an answer).
std::vector<hal::CanFrame> read_answer(hal::LoopbackBus& bus) {
  std::vector<hal::CanFrame> v;
  hal::CanFrame f;
  while (bus.receive(f, 2'000'000'000) == hal::ReceiveResult::kOk) {
    v.push_back(f);
    if (f.id == proto::kIdMotorStatusBase + 2) break;
  }
  return v;
}

// Lockstep: a repeated Sync(k) gets the same answer (no second measurement), commands of step k advance
// the plant one period, and the pose frames carry exactly the plant's measurement through the wire model.
TEST(EmulatorNode, LockstepAnswerAndRepeatedSync) {
  const auto sc = find_scenario("s1");
  ASSERT_TRUE(sc.has_value());
  hal::LoopbackHub hub;
  hal::LoopbackBus emu_bus(hub);
  hal::LoopbackBus peer(hub);
  Plant plant(PlantParams{}, PlantOptions{}, sc->initial_pose);
  EmulatorOptions o;
  o.mode = EmulatorMode::kLockstep;
  o.steps = 2;
  o.idle_timeout_s = 5.0;
  Emulator emu(plant, control::Trajectory::paper(), o);
  hal::SteadyClock clock;
  int rc = -1;
  std::thread t([&] { rc = emu.run(emu_bus, clock, nullptr); });

  ASSERT_EQ(peer.send(enc(proto::Sync{0})), hal::SendResult::kOk);
  const auto a0 = read_answer(peer);
  ASSERT_EQ(peer.send(enc(proto::Sync{0})), hal::SendResult::kOk);
  const auto a0_again = read_answer(peer);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 2.5, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, -1.25, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::Sync{1})), hal::SendResult::kOk);
  const auto a1 = read_answer(peer);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 0.0, 1, proto::MotorMode::kOff})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, 0.0, 1, proto::MotorMode::kOff})),
            hal::SendResult::kOk);
  t.join();
  ASSERT_EQ(rc, 0);

  ASSERT_EQ(a0.size(), 7U);  // 3 heartbeats (k = 0), PoseXY, PoseHeading, MotorStatus R, L
  ASSERT_EQ(a0_again.size(), a0.size());
  for (std::size_t i = 0; i < a0.size(); ++i) EXPECT_TRUE(same_content(a0[i], a0_again[i])) << i;
  EXPECT_EQ(emu.counters().duplicate_syncs, 1U);
  ASSERT_EQ(a1.size(), 4U);          // no heartbeats at k = 1
  EXPECT_EQ(a1.back().data[7], 1U);  // status counter 1
  ASSERT_EQ(emu.rows().size(), 2U);
  EXPECT_EQ(emu.rows()[0].u_as_V, (Vec2{2.5, -1.25}));
  EXPECT_EQ(emu.rows()[1].u_as_V, Vec2::Zero());  // mode off

  // The same plant in process: measure, advance under the commands, measure again.
  Plant ref(PlantParams{}, PlantOptions{}, sc->initial_pose);
  const control::Measurement m0 = ref.measure();
  ref.advance(0.02, Vec2{2.5, -1.25});
  const control::Measurement m1 = ref.measure();
  auto pose_frames = [](const control::Measurement& m, std::uint8_t c) {
    const runtime::WirePose p = runtime::pose_from_measurement(PlantParams{}.geometry(), m);
    return std::pair{enc(proto::PoseXY{p.x0_m, p.y0_m, c}), enc(proto::PoseHeading{p.phi_rad, c, 100})};
  };
  const auto [xy0, h0] = pose_frames(m0, 0);
  const auto [xy1, h1] = pose_frames(m1, 1);
  EXPECT_TRUE(same_content(a0[3], xy0));
  EXPECT_TRUE(same_content(a0[4], h0));
  EXPECT_TRUE(same_content(a1[0], xy1));
  EXPECT_TRUE(same_content(a1[1], h1));
  EXPECT_EQ(emu.rows()[1].q, ref.state().q);
}

// Fault injection: a faulted driver reports its bits and applies 0 V; the other driver is unaffected.
TEST(EmulatorNode, LockstepFaultInjection) {
  hal::LoopbackHub hub;
  hal::LoopbackBus emu_bus(hub);
  hal::LoopbackBus peer(hub);
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kLockstep;
  o.steps = 1;
  o.fault_at_s = 0.0;
  o.fault_driver = 1;  // right
  o.fault_bits = proto::kFaultOvertemperature;
  Emulator emu(plant, control::Trajectory::paper(), o);
  hal::SteadyClock clock;
  std::thread t([&] { (void)emu.run(emu_bus, clock, nullptr); });
  ASSERT_EQ(peer.send(enc(proto::Sync{0})), hal::SendResult::kOk);
  const auto a = read_answer(peer);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 4.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, 4.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  t.join();
  proto::MotorStatus sr;
  proto::DecodeCounters dc;
  ASSERT_EQ(proto::decode(a[a.size() - 2], sr, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(sr.fault_bits & proto::kFaultMask, proto::kFaultOvertemperature);
  ASSERT_EQ(emu.rows().size(), 1U);
  EXPECT_EQ(emu.rows()[0].u_as_V, (Vec2{0.0, 4.0}));
}

}  // namespace
}  // namespace wmr::sim::node

namespace wmr::sim::node {
namespace {

// A bus whose frames "arrive" at scripted times of a ManualClock: receive() hands out the next item whose
// arrival time has come; an item without a frame is a datagram the bus rejects (junk).
class ScriptedBus final : public hal::CanBus {
 public:
  struct Item {
    std::int64_t t_ns;
    bool junk;
    hal::CanFrame frame;
  };
  ScriptedBus(const hal::ManualClock& clock, std::vector<Item> items) : clock_(clock), items_(std::move(items)) {
    std::stable_sort(items_.begin(), items_.end(), [](const Item& a, const Item& b) { return a.t_ns < b.t_ns; });
  }
  hal::SendResult send(const hal::CanFrame&) override { return hal::SendResult::kOk; }
  hal::ReceiveResult receive(hal::CanFrame& out, std::int64_t) override {
    if (next_ >= items_.size() || items_[next_].t_ns > clock_.now_ns()) return hal::ReceiveResult::kTimeout;
    const Item& it = items_[next_++];
    if (it.junk) return hal::ReceiveResult::kRejected;
    out = it.frame;
    return hal::ReceiveResult::kOk;
  }
  [[nodiscard]] hal::BusState state() const override { return hal::BusState::kActive; }
  [[nodiscard]] const hal::BusCounters& counters() const override { return counters_; }
  void note_dropped() override {}

 private:
  const hal::ManualClock& clock_;
  std::vector<Item> items_;
  std::size_t next_ = 0;
  hal::BusCounters counters_{};
};

constexpr std::int64_t kMs = 1'000'000;

double command_of(std::uint64_t k) { return 1.0 + 0.01 * static_cast<double>(k); }  // the firmware's V(k)

// Real time, 0.6 s: the firmware's Sync(k) + commands every 20 ms, beside a junk flood of 10k datagrams/s
// (10 per ms) and, every cycle, spoofed MotorCommandR frames: +24 V with a wrong CRC, -24 V with a counter
// 50 ahead (jump). (A valid command with the counter already taken is a second sender: the driver stops,
// EmulatorSecurity.* below.)
// The drivers drain everything every tick, never apply a spoof, and apply exactly the command of the
// current cycle (never one older than the 100 ms watchdog); every rejection is counted.
TEST(EmulatorNodeFault, RealtimeJunkFloodAndSpoofsAreNeverApplied) {
  constexpr std::uint64_t kCycles = 30;
  std::vector<ScriptedBus::Item> items;
  for (std::uint64_t k = 0; k < kCycles; ++k) {
    const std::int64_t t0 = static_cast<std::int64_t>(k) * 20 * kMs;
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    items.push_back({t0, false, enc(proto::Sync{c})});
    items.push_back({t0 + kMs / 4, false,
                     enc(proto::MotorCommand{proto::Motor::kRight, command_of(k), c, proto::MotorMode::kVoltage})});
    items.push_back({t0 + kMs / 4, false,
                     enc(proto::MotorCommand{proto::Motor::kLeft, -command_of(k), c, proto::MotorMode::kVoltage})});
    hal::CanFrame bad_crc = enc(
        proto::MotorCommand{proto::Motor::kRight, 24.0, static_cast<std::uint8_t>(c + 1U), proto::MotorMode::kVoltage});
    bad_crc.data[4] ^= 0x5AU;
    items.push_back({t0 + 2 * kMs, false, bad_crc});
    items.push_back({t0 + 4 * kMs, false,
                     enc(proto::MotorCommand{proto::Motor::kRight, -24.0, static_cast<std::uint8_t>(c + 50U),
                                             proto::MotorMode::kVoltage})});
  }
  std::uint64_t junk = 0;
  for (std::int64_t t = 0; t < static_cast<std::int64_t>(kCycles) * 20 * kMs - kMs; t += kMs / 10) {
    items.push_back({t, true, hal::CanFrame{}});
    ++junk;
  }
  hal::ManualClock clock(0);
  ScriptedBus bus(clock, std::move(items));
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kRealtime;
  o.duration_s = static_cast<double>(kCycles) * 0.02;
  Emulator emu(plant, control::Trajectory::paper(), o);
  ASSERT_EQ(emu.run(bus, clock, nullptr), 0);
  ASSERT_EQ(emu.rows().size(), kCycles);
  for (const EmulatorRow& r : emu.rows()) {
    const auto k = static_cast<std::uint64_t>(std::floor(r.t_s / 0.02 + 1e-9));
    EXPECT_EQ(r.u_as_V(0), proto::quantize(proto::spec::kMotorCommand[0], command_of(k))) << "t " << r.t_s;
    EXPECT_EQ(r.u_as_V(1), proto::quantize(proto::spec::kMotorCommand[0], -command_of(k))) << "t " << r.t_s;
    EXPECT_EQ(r.status_bits_r & proto::kStatusWatchdogTripped, 0) << "t " << r.t_s;
  }
  const EmulatorCounters& c = emu.counters();
  EXPECT_EQ(c.rx_rejected, junk);
  EXPECT_EQ(c.decode.bad_crc, kCycles);
  EXPECT_EQ(c.e2e[0].repeated, 0U);
  EXPECT_EQ(c.command_conflicts, 0U);
  EXPECT_GE(c.e2e[0].wrong_sequence, kCycles - 1);
  EXPECT_EQ(c.commands_rejected, c.decode.bad_crc + c.e2e[0].repeated + c.e2e[0].wrong_sequence + c.e2e[0].resync);
  EXPECT_EQ(c.e2e[0].accepted(), kCycles);
  EXPECT_EQ(c.e2e[1].accepted(), kCycles);
}

// A command whose Sync is older than the watchdog (a queue that backed up elsewhere) is not applied, and
// never restarts the watchdog: the drivers judge its age by its counter, not by when they read it.
TEST(EmulatorNodeFault, RealtimeLateCommandsDoNotRestartTheWatchdog) {
  std::vector<ScriptedBus::Item> items;
  items.push_back({0, false, enc(proto::Sync{0})});
  items.push_back({kMs / 2, false, enc(proto::MotorCommand{proto::Motor::kRight, 5.0, 0, proto::MotorMode::kVoltage})});
  items.push_back({kMs / 2, false, enc(proto::MotorCommand{proto::Motor::kLeft, 5.0, 0, proto::MotorMode::kVoltage})});
  // Sync(1) came at 20 ms, but its commands reach the driver only at 150 ms (130 ms late).
  items.push_back({20 * kMs, false, enc(proto::Sync{1})});
  items.push_back(
      {150 * kMs, false, enc(proto::MotorCommand{proto::Motor::kRight, 7.0, 1, proto::MotorMode::kVoltage})});
  items.push_back(
      {150 * kMs, false, enc(proto::MotorCommand{proto::Motor::kLeft, 7.0, 1, proto::MotorMode::kVoltage})});
  hal::ManualClock clock(0);
  ScriptedBus bus(clock, std::move(items));
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kRealtime;
  o.duration_s = 0.3;
  Emulator emu(plant, control::Trajectory::paper(), o);
  ASSERT_EQ(emu.run(bus, clock, nullptr), 0);
  for (const EmulatorRow& r : emu.rows()) {
    if (r.t_s < 0.1) {
      EXPECT_EQ(r.u_as_V(0), 5.0) << "t " << r.t_s;
    } else if (r.t_s > 0.1 + 1e-9) {
      EXPECT_EQ(r.u_as_V, Vec2::Zero()) << "t " << r.t_s;  // the 7 V command was never applied
    }
  }
  EXPECT_EQ(emu.counters().undated_commands, 2U);
}

// Lockstep: a spoofed command for the current step (valid format, wrong CRC) is rejected and counted, the
// firmware's command is applied; a valid command with a counter that does not advance (a replay) is a
// command conflict: the driver stops.
TEST(EmulatorNodeFault, LockstepSpoofedCommandsAreRejected) {
  hal::LoopbackHub hub;
  hal::LoopbackBus emu_bus(hub);
  hal::LoopbackBus peer(hub);
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kLockstep;
  o.steps = 2;
  o.idle_timeout_s = 5.0;
  Emulator emu(plant, control::Trajectory::paper(), o);
  hal::SteadyClock clock;
  int rc = -1;
  std::thread t([&] { rc = emu.run(emu_bus, clock, nullptr); });
  ASSERT_EQ(peer.send(enc(proto::Sync{0})), hal::SendResult::kOk);
  (void)read_answer(peer);
  hal::CanFrame spoof = enc(proto::MotorCommand{proto::Motor::kRight, 24.0, 0, proto::MotorMode::kVoltage});
  spoof.data[0] ^= 0x01U;  // wrong CRC
  ASSERT_EQ(peer.send(spoof), hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 2.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, 3.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::Sync{1})), hal::SendResult::kOk);
  (void)read_answer(peer);
  // Non-advancing counter (a replay of step 0's command) ahead of the real one of step 1.
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, -24.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 2.5, 1, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, 3.5, 1, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  t.join();
  ASSERT_EQ(rc, 0);
  ASSERT_EQ(emu.rows().size(), 2U);
  EXPECT_EQ(emu.rows()[0].u_as_V, (Vec2{2.0, 3.0}));
  // The replayed step-0 command (valid, counter 0, other bytes than the accepted one) is a second sender on
  // MotorCommandR: the right driver stops (0 V; FaultBits bit5 from its next status) instead of applying either.
  EXPECT_EQ(emu.rows()[1].u_as_V, (Vec2{0.0, 3.5}));
  EXPECT_EQ(emu.counters().command_conflicts, 1U);
  EXPECT_EQ(emu.counters().decode.bad_crc, 1U);
  EXPECT_EQ(emu.counters().e2e[0].repeated, 1U);
  EXPECT_EQ(emu.counters().commands_rejected, 2U);
}

// Injected output-stage fault: from applied_offset_at_s the driver applies and reports command + offset.
TEST(EmulatorNodeFault, AppliedOffsetIsAppliedAndReported) {
  hal::LoopbackHub hub;
  hal::LoopbackBus emu_bus(hub);
  hal::LoopbackBus peer(hub);
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kLockstep;
  o.steps = 2;
  o.applied_offset_at_s = 0.02;
  o.applied_offset_V = 1.5;
  o.applied_offset_driver = 2;  // left
  Emulator emu(plant, control::Trajectory::paper(), o);
  hal::SteadyClock clock;
  std::thread t([&] { (void)emu.run(emu_bus, clock, nullptr); });
  ASSERT_EQ(peer.send(enc(proto::Sync{0})), hal::SendResult::kOk);
  (void)read_answer(peer);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 2.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, 2.0, 0, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::Sync{1})), hal::SendResult::kOk);
  const auto a1 = read_answer(peer);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kRight, 2.0, 1, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  ASSERT_EQ(peer.send(enc(proto::MotorCommand{proto::Motor::kLeft, 2.0, 1, proto::MotorMode::kVoltage})),
            hal::SendResult::kOk);
  t.join();
  proto::MotorStatus sl;
  proto::DecodeCounters dc;
  ASSERT_EQ(proto::decode(a1.back(), sl, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(sl.applied_voltage_V, 3.5);  // status of step 1: command of step 0 + 1.5 V
  ASSERT_EQ(emu.rows().size(), 2U);
  EXPECT_EQ(emu.rows()[0].u_as_V, (Vec2{2.0, 2.0}));  // before the injection time
  EXPECT_EQ(emu.rows()[1].u_as_V, (Vec2{2.0, 3.5}));
}

// A ScriptedBus whose emulator stalls once: the first receive() at or after stall_at_ns finds the clock
// stall_ns later (the process was not scheduled), so everything that arrived meanwhile is drained in one
// tick and the ticks then catch up in a burst.
class StallingBus final : public hal::CanBus {
 public:
  StallingBus(hal::ManualClock& clock, std::vector<ScriptedBus::Item> items, std::int64_t stall_at_ns,
              std::int64_t stall_ns)
      : clock_(clock), inner_(clock, std::move(items)), stall_at_ns_(stall_at_ns), stall_ns_(stall_ns) {}
  hal::SendResult send(const hal::CanFrame& f) override { return inner_.send(f); }
  hal::ReceiveResult receive(hal::CanFrame& out, std::int64_t timeout_ns) override {
    if (!stalled_ && clock_.now_ns() >= stall_at_ns_) {
      stalled_ = true;
      clock_.set_ns(stall_at_ns_ + stall_ns_);
    }
    return inner_.receive(out, timeout_ns);
  }
  [[nodiscard]] hal::BusState state() const override { return inner_.state(); }
  [[nodiscard]] const hal::BusCounters& counters() const override { return inner_.counters(); }
  void note_dropped() override {}

 private:
  hal::ManualClock& clock_;
  ScriptedBus inner_;
  std::int64_t stall_at_ns_;
  std::int64_t stall_ns_;
  bool stalled_ = false;
};

// The CiA 402 drives' heartbeat consumer (0x1016:1 = node 4, 60 ms: 3 periods at 50 Hz) in real time. The
// firmware's SYNC goes out every 20 ms, its heartbeat (0x704) 10 ms later until last_hb_ms; the emulator
// stalls for 150 ms at 200 ms (the SYNCs and heartbeats of the stall are drained in one tick, in order). Returns the drives' heartbeat events (consumer timeouts, EMCY 0x8130) after duration_s.
std::uint64_t cia402_heartbeat_events(std::int64_t last_hb_ms, double duration_s) {
  namespace co = hal::canopen;
  constexpr std::uint8_t kMaster = 4;
  constexpr std::uint32_t kConsumerMs = 60;
  std::vector<ScriptedBus::Item> items;
  for (const std::uint8_t node : {std::uint8_t{5}, std::uint8_t{6}}) {
    items.push_back(
        {kMs, false,
         co::sdo_download(node, co::kObjConsumerHeartbeat, 1, (std::uint32_t{kMaster} << 16U) | kConsumerMs, 4)});
  }
  for (std::int64_t ms = 0; ms < static_cast<std::int64_t>(duration_s * 1e3); ms += 20) {
    items.push_back({ms * kMs, false, co::std_frame(co::kCobSync, 0)});  // SYNC at the cycle start
  }
  for (std::int64_t ms = 10; ms <= last_hb_ms; ms += 20) {
    hal::CanFrame hb = co::std_frame(co::kCobHeartbeatBase + kMaster, 1);
    hb.data[0] = 0x05;  // operational
    items.push_back({ms * kMs, false, hb});
  }
  hal::ManualClock clock(0);
  StallingBus bus(clock, std::move(items), 200 * kMs, 150 * kMs);
  Plant plant(PlantParams{}, PlantOptions{}, Vec3{0.0, 0.0, 0.0});
  EmulatorOptions o;
  o.mode = EmulatorMode::kRealtime;
  o.realtime_wait_sync = false;
  o.driver_profile = wmr::drivers::ProfileKind::kCia402;
  o.duration_s = duration_s;
  Emulator emu(plant, control::Trajectory::paper(), o);
  EXPECT_EQ(emu.run(bus, clock, nullptr), 0);
  EXPECT_NE(emu.cia402(), nullptr);
  if (emu.cia402() == nullptr) return 0;
  EXPECT_EQ(emu.cia402()->drive(0).counters().heartbeat_events, emu.cia402()->drive(1).counters().heartbeat_events);
  return emu.cia402()->drive(0).counters().heartbeat_events;
}

// On-time heartbeats drained in a burst after a stall of the emulator are judged by when they arrived (the
// clock at reception), not by the emulator's schedule: no heartbeat event. A firmware that really stops
// (its last heartbeat at 490 ms) still trips the consumer within 3 periods (+ 1 ms tick).
TEST(EmulatorNodeFault, RealtimeCia402HeartbeatsAreJudgedByArrival) {
  EXPECT_EQ(cia402_heartbeat_events(590, 0.6), 0U) << "false heartbeat timeout after the emulator's stall";
  EXPECT_EQ(cia402_heartbeat_events(490, 0.545), 0U);  // 55 ms after the last heartbeat: no event yet
  EXPECT_EQ(cia402_heartbeat_events(490, 0.552), 1U);  // 61 ms after it: the consumer tripped
}

}  // namespace
}  // namespace wmr::sim::node
