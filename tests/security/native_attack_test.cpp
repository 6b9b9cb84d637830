// Attacks of a third node on the native protocol (wmr.dbc), each against the real code that must stop it:
// the emulator's motor drivers (sim/node/emulator_node, real time on a ManualClock, frames scripted in
// time) and the firmware cycle (firmware/runtime/firmware_cycle). Every test fails on a build without the
// protection it names.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "firmware/runtime/firmware_cycle.hpp"
#include "hal/can/can_bus.hpp"
#include "hal/clock/clock.hpp"
#include "sim/node/emulator_node.hpp"
#include "tests/runtime/firmware_cycle_test_support.hpp"
#include "tests/security/scripted_bus.hpp"

namespace wmr {
namespace {

namespace proto = hal::protocol;
using hal::CanFrame;

constexpr std::int64_t kMs = 1'000'000;

using security_test::encode_frame;  // tests/security/scripted_bus.hpp
using security_test::firmware_V;
using security_test::ScriptedBus;
constexpr double kReplayed_V = 20.0;  // what the recorded (replayed) commands carry

// The emulator's drivers in real time for kCycles periods under the scripted frames.
struct DriverRun {
  std::vector<sim::node::EmulatorRow> rows;
  sim::node::EmulatorCounters counters;
};
DriverRun run_drivers(std::vector<ScriptedBus::Item> items, std::uint64_t cycles) {
  hal::ManualClock clock(0);
  ScriptedBus bus(clock, std::move(items));
  sim::Plant plant(sim::PlantParams{}, sim::PlantOptions{}, sim::Vec3{0.0, 0.0, 0.0});
  sim::node::EmulatorOptions o;
  o.mode = sim::node::EmulatorMode::kRealtime;
  o.duration_s = static_cast<double>(cycles) * 0.02;
  sim::node::Emulator emu(plant, control::Trajectory::paper(), o);
  EXPECT_EQ(emu.run(bus, clock, nullptr), 0);
  return DriverRun{emu.rows(), emu.counters()};
}

// Replay + one spoofed Sync: from cycle 10 to 29 an attacker replays the firmware's own recorded commands
// (byte-exact frames with valid CRCs, recorded 256 cycles earlier: the same counters, 20 V) just after each
// Sync and before the firmware's command, after one spoofed Sync that re-dates the next counter. The
// firmware's commands then come second. The drivers see two different valid commands for one counter: they
// stop (0 V, FaultBits bit5) instead of applying the replay, and follow the firmware again after the attack.
TEST(SecurityNative, ReplayAheadOfTheFirmwareWithASpoofedSyncDrivesNoWheel) {
  constexpr std::uint64_t kCycles = 45;
  std::vector<ScriptedBus::Item> items;
  for (std::uint64_t k = 0; k < kCycles; ++k) {
    const std::int64_t t0 = static_cast<std::int64_t>(k) * 20 * kMs;
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    items.push_back({t0, encode_frame(proto::Sync{c})});
    if (k >= 10 && k < 30) {
      if (k == 10) items.push_back({t0 + kMs / 4, encode_frame(proto::Sync{static_cast<std::uint8_t>(c + 1U)})});
      for (const proto::Motor m : {proto::Motor::kRight, proto::Motor::kLeft}) {
        items.push_back(
            {t0 + kMs / 2, encode_frame(proto::MotorCommand{m, kReplayed_V, c, proto::MotorMode::kVoltage})});
      }
    }
    items.push_back({t0 + kMs, encode_frame(proto::MotorCommand{proto::Motor::kRight, firmware_V(k), c,
                                                                proto::MotorMode::kVoltage})});
    items.push_back({t0 + kMs, encode_frame(proto::MotorCommand{proto::Motor::kLeft, -firmware_V(k), c,
                                                                proto::MotorMode::kVoltage})});
  }
  const DriverRun r = run_drivers(std::move(items), kCycles);
  ASSERT_EQ(r.rows.size(), kCycles);
  std::uint64_t replay_applied = 0;
  std::uint64_t conflict_rows = 0;
  for (const sim::node::EmulatorRow& row : r.rows) {
    const auto k = static_cast<std::uint64_t>(std::floor(row.t_s / 0.02 + 1e-9));
    for (int i = 0; i < 2; ++i) {
      if (std::fabs(row.u_as_V(i) - kReplayed_V) < 1e-9) ++replay_applied;
    }
    if (k >= 10 && k < 30) {
      EXPECT_EQ(row.u_as_V, sim::Vec2::Zero()) << "k " << k;
      if ((row.status_bits_r & proto::kFaultCommandConflict) != 0) ++conflict_rows;
    }
    if (k < 10 || k >= 36) {
      EXPECT_EQ(row.u_as_V(0), proto::quantize(proto::spec::kMotorCommand[0], firmware_V(k))) << "k " << k;
    }
  }
  EXPECT_EQ(replay_applied, 0U);
  EXPECT_EQ(conflict_rows, 20U);
  EXPECT_GE(r.counters.command_conflicts, 40U);  // both drivers, every attacked cycle
}

// A CRC-aware forger (computes the E2E CRC, picks its own counters ahead of the firmware's) makes a driver
// apply 24 V; the driver reports what it applies, with the forged command's counter + 1, which answers no
// command the firmware sent. The firmware compares the report with every command it kept: FaultReason 13
// within 3 cycles, whatever the counters say.
TEST(SecurityNative, ACrcAwareForgersVoltageIsAnAppliedVoltageMismatch) {
  using namespace runtime;
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 10; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  const std::uint64_t k0 = k;
  std::uint64_t k_fault = 0;
  for (; k < k0 + 10; ++k) {
    auto f = frames_for(k, Inputs{});
    for (CanFrame& fr : f) {
      if (fr.id == proto::kIdMotorStatusBase + 1) {
        // The forger's command carried counter k + 3: the status answering it carries k + 4.
        fr = enc(proto::MotorStatus{proto::Motor::kRight, 0, 24.0, 0, static_cast<std::uint8_t>((k + 4U) & 0xFFU)});
      }
    }
    const Out o = run(cycle, k, f);
    if (k_fault == 0 && stopped(o)) k_fault = k;
  }
  ASSERT_NE(k_fault, 0U) << "the forged 24 V were never detected";
  EXPECT_LT(k_fault - k0, 3U);
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kAppliedVoltageMismatch);
  EXPECT_GE(cycle.counters().drivers.applied_unmatched, 2U);
}

// What the firmware publishes while its EStop is latched.
std::uint32_t challenge(const runtime::FirmwareCycle& cycle) {
  proto::ResetChallenge rc;
  EXPECT_TRUE(cycle.reset_challenge(rc));
  return rc.nonce;
}

// Reset replay: the operator's two resets of a run are recorded (each answering its challenge); after a
// third EStop both recorded frames are replayed: the EStop stays latched (a new latch, a new nonce). A reset
// recorded in another run (another seed) does not reset either; the answer to the current challenge does.
TEST(SecurityNative, RecordedResetsNeverClearANewEStop) {
  using namespace runtime;
  CycleConfig cfg;
  cfg.reset_nonce_seed = 0x1234'5678'9ABC'DEF0ULL;
  FirmwareCycle cycle(cfg);
  std::uint64_t k = 0;
  for (; k < 5; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  std::vector<CanFrame> recorded;
  std::uint8_t estop_counter = 0;
  for (std::uint8_t reset_counter = 7; reset_counter < 9; ++reset_counter) {
    auto f = frames_for(k, Inputs{});
    f.push_back(enc(proto::EStop{proto::EStopReason::kOperator, estop_counter++}));
    ASSERT_TRUE(stopped(run(cycle, k++, f)));
    recorded.push_back(enc(proto::EStopReset{reset_counter, challenge(cycle)}));
    f = frames_for(k, Inputs{});
    f.push_back(recorded.back());
    ASSERT_TRUE(driving(run(cycle, k++, f))) << "the operator's reset answers the challenge";
  }
  EXPECT_NE(proto::EStopReset{}.nonce, 1U);
  auto f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStop{proto::EStopReason::kOperator, estop_counter++}));
  ASSERT_TRUE(stopped(run(cycle, k++, f)));
  for (int i = 0; i < 10; ++i, ++k) {
    f = frames_for(k, Inputs{});
    f.push_back(recorded[static_cast<std::size_t>(i % 2)]);
    EXPECT_TRUE(stopped(run(cycle, k, f))) << "a replayed reset cleared the EStop at k " << k;
  }
  // The copy of the last accepted reset fails its counter already; the older one its nonce.
  EXPECT_EQ(cycle.counters().resets_wrong_nonce, 5U);
  EXPECT_EQ(cycle.counters().resets_rejected, 5U);
  // A reset recorded in another run: its firmware had another seed.
  CycleConfig other_cfg = cfg;
  other_cfg.reset_nonce_seed = 42;
  FirmwareCycle other(other_cfg);
  std::uint64_t j = 0;
  for (; j < 3; ++j) (void)run(other, j, frames_for(j, Inputs{}));
  f = frames_for(j, Inputs{});
  f.push_back(enc(proto::EStop{proto::EStopReason::kOperator, 0}));
  (void)run(other, j++, f);
  const CanFrame foreign = enc(proto::EStopReset{20, challenge(other)});
  f = frames_for(k, Inputs{});
  f.push_back(foreign);
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  // The answer to the current challenge resets.
  f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStopReset{21, challenge(cycle)}));
  EXPECT_TRUE(driving(run(cycle, k++, f)));
}

// The drivers' own EStop latch: a recorded reset (another nonce than the firmware's current challenge)
// leaves them at 0 V; the reset that answers the challenge releases them.
TEST(SecurityNative, TheDriversIgnoreARecordedReset) {
  constexpr std::uint64_t kCycles = 20;
  std::vector<ScriptedBus::Item> items;
  for (std::uint64_t k = 0; k < kCycles; ++k) {
    const std::int64_t t0 = static_cast<std::int64_t>(k) * 20 * kMs;
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    items.push_back({t0, encode_frame(proto::Sync{c})});
    items.push_back(
        {t0 + kMs, encode_frame(proto::MotorCommand{proto::Motor::kRight, 3.0, c, proto::MotorMode::kVoltage})});
    items.push_back(
        {t0 + kMs, encode_frame(proto::MotorCommand{proto::Motor::kLeft, 3.0, c, proto::MotorMode::kVoltage})});
    if (k >= 2) items.push_back({t0 + 2 * kMs, encode_frame(proto::ResetChallenge{0xC0FFEE01U, c})});
  }
  items.push_back({2 * 20 * kMs + kMs / 2, encode_frame(proto::EStop{proto::EStopReason::kOperator, 0})});
  items.push_back({5 * 20 * kMs + 5 * kMs, encode_frame(proto::EStopReset{3, 0x0BADF00DU})});  // recorded
  items.push_back({8 * 20 * kMs + 5 * kMs, encode_frame(proto::EStopReset{4, 0xC0FFEE01U})});  // the answer
  const DriverRun r = run_drivers(std::move(items), kCycles);
  ASSERT_EQ(r.rows.size(), kCycles);
  for (const sim::node::EmulatorRow& row : r.rows) {
    const auto k = static_cast<std::uint64_t>(std::floor(row.t_s / 0.02 + 1e-9));
    if (k >= 3 && k < 8) {
      EXPECT_TRUE(row.estop) << "k " << k;
      EXPECT_EQ(row.u_as_V, sim::Vec2::Zero()) << "k " << k;
    }
    if (k >= 9) {
      EXPECT_FALSE(row.estop) << "k " << k;
    }
  }
  EXPECT_EQ(r.counters.resets_wrong_nonce, 1U);
}

// Noise on the EStop / EStopReset ids (random 11-bit ids hitting 0x001 / 0x002 with bad CRCs): three bad
// frames make those streams failing (FaultReason 14, the robot stops), but streams that never carry good
// frames recover after a quiet second, counted; corruption that goes on keeps the robot stopped.
TEST(SecurityNative, NoiseOnTheEStopIdsDoesNotLatchE2EFailure) {
  using namespace runtime;
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 5; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  auto noise = [](std::uint32_t id, std::uint8_t salt) {
    CanFrame f;
    f.id = id;
    f.dlc = id == proto::kIdEStop ? 3 : 7;
    for (std::uint8_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(0x5A + 17 * i + salt);
    f.data[0] = id == proto::kIdEStop ? 1 : proto::kEStopResetKey;  // in range: only the CRC is wrong
    f.data[f.dlc - 1] = static_cast<std::uint8_t>(proto::e2e::frame_crc(f.id, f.data.data(), f.dlc) ^ 0x01U);
    return f;
  };
  auto f = frames_for(k, Inputs{});
  for (std::uint8_t i = 0; i < 3; ++i) f.push_back(noise(proto::kIdEStopReset, i));
  Out o = run(cycle, k++, f);
  ASSERT_TRUE(stopped(o));
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kE2EFailure);
  std::uint64_t k_drive = 0;
  for (; k < 200 && k_drive == 0; ++k) {
    if (driving(run(cycle, k, frames_for(k, Inputs{})))) k_drive = k;
  }
  ASSERT_NE(k_drive, 0U) << "E2EFailure latched by three noisy frames";
  EXPECT_LE(k_drive, 5U + 1U + proto::e2e::Config{}.recover_quiet_periods + 1U);
  EXPECT_EQ(cycle.counters().e2e_reset.failures, 1U);
  EXPECT_EQ(cycle.counters().e2e_reset.recoveries, 1U);
  // Continuous corruption on the EStop id: stopped for as long as it lasts.
  for (const std::uint64_t end = k + 120; k < end; ++k) {
    f = frames_for(k, Inputs{});
    f.push_back(noise(proto::kIdEStop, static_cast<std::uint8_t>(k)));
    o = run(cycle, k, f);
    if (k >= end - 117) {
      EXPECT_TRUE(stopped(o)) << k;
    }
  }
}

// A firmware that ran one cycle late and then skipped cycles (real time on a loaded computer): cycle 20
// goes out 7 periods late (Sync and commands at 540 ms instead of 400 ms) and the loop then skips to
// k = 28 (its counter steps by 8 one period after the late frames). The drivers' window (periods since
// the last used frame + 1 = 2, at least max_delta = 5) never covers the step again: without a resync
// every later command and Sync is out of sequence for the rest of the run. The drivers follow the
// firmware again once no command was used for more than the quiet periods (two frames in sequence).
TEST(FaultNative, DriversFollowTheFirmwareAgainAfterALateCycleAndSkippedCycles) {
  constexpr std::uint64_t kCycles = 60;
  constexpr std::uint64_t kLate = 20;                            // the cycle that went out late
  constexpr std::uint64_t kLatePeriods = 7;                      // ... by this many periods
  constexpr std::uint64_t kResumed = kLate + kLatePeriods + 1U;  // the first cycle after the skip
  std::vector<ScriptedBus::Item> items;
  for (std::uint64_t k = 0; k < kCycles; ++k) {
    if (k > kLate && k < kResumed) continue;  // skipped cycles: nothing sent
    const std::uint64_t slot = k == kLate ? kLate + kLatePeriods : k;
    const std::int64_t t0 = static_cast<std::int64_t>(slot) * 20 * kMs;
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    items.push_back({t0, encode_frame(proto::Sync{c})});
    items.push_back({t0 + kMs, encode_frame(proto::MotorCommand{proto::Motor::kRight, firmware_V(k), c,
                                                                proto::MotorMode::kVoltage})});
    items.push_back({t0 + kMs, encode_frame(proto::MotorCommand{proto::Motor::kLeft, -firmware_V(k), c,
                                                                proto::MotorMode::kVoltage})});
  }
  const DriverRun r = run_drivers(std::move(items), kCycles);
  ASSERT_EQ(r.rows.size(), kCycles);
  std::uint64_t k_drive = 0;  // the first row after the skip that applies the firmware's command
  for (const sim::node::EmulatorRow& row : r.rows) {
    const auto k = static_cast<std::uint64_t>(std::floor(row.t_s / 0.02 + 1e-9));
    if (k < kLate) {
      EXPECT_EQ(row.u_as_V(0), proto::quantize(proto::spec::kMotorCommand[0], firmware_V(k))) << "k " << k;
    }
    if (k_drive == 0 && k >= kResumed &&
        row.u_as_V(0) == proto::quantize(proto::spec::kMotorCommand[0], firmware_V(k))) {
      k_drive = k;
    }
    if (k_drive != 0) {
      EXPECT_EQ(row.u_as_V(0), proto::quantize(proto::spec::kMotorCommand[0], firmware_V(k))) << "k " << k;
      EXPECT_EQ(row.u_as_V(1), proto::quantize(proto::spec::kMotorCommand[0], -firmware_V(k))) << "k " << k;
    }
  }
  ASSERT_NE(k_drive, 0U) << "the drivers rejected every command after the skip";
  // Quiet for more than max_delta periods, then a candidate, a kResync and the first used command.
  EXPECT_LE(k_drive, kResumed + proto::e2e::Config{}.max_delta + 3U);
  EXPECT_EQ(r.counters.e2e[0].resync, 1U);
  EXPECT_EQ(r.counters.e2e[1].resync, 1U);
}

}  // namespace
}  // namespace wmr
