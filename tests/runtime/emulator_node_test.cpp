// Unit tests of the emulator node (sim/node/emulator_node) over the loopback bus: the drivers' command
// watchdog in real time (on a manual clock), and the lockstep answer (repeated Sync -> same answer, no
// extra measurement drawn; the answer's content equals the plant's own measurement path).
#include "sim/node/emulator_node.hpp"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "firmware/runtime/pose_wire.hpp"
#include "hal/can/loopback_bus.hpp"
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
  ASSERT_EQ(a1.size(), 4U);  // no heartbeats at k = 1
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
