// The authenticated command mode ([security] auth = cmac, hal/protocol/secoc.hpp): the CMAC wiring against
// RFC 4493's test vector, the key file rules, and the emulator's drivers under the replay and forger
// attacks with the mode on (never applied) and off (the same forger is applied: the mode is what stops it).
#include "hal/protocol/secoc.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "hal/clock/clock.hpp"
#include "sim/node/emulator_node.hpp"
#include "tests/security/scripted_bus.hpp"

namespace wmr {
namespace {

namespace proto = hal::protocol;
namespace secoc = hal::protocol::secoc;
using hal::CanFrame;

constexpr std::int64_t kMs = 1'000'000;
const secoc::Key kRfcKey = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                            0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};

// RFC 4493 section 4, Example 2 (K = 2b7e1516..., M = 6bc1bee2 2e409f96 e93d7e11 7393172a, T = 070a16b4
// 6b4d4144 f79bdd9d d04a287c): the message laid out as FV | id R | payload R | id L | payload L.
TEST(Secoc, CmacAes128MatchesRfc4493) {
  secoc::CommandAuthenticator a;
  EXPECT_FALSE(a.keyed());
  a.set_key(kRfcKey);
  ASSERT_TRUE(a.keyed());
  CanFrame r;
  r.id = 0x3de9;  // bytes e9 3d
  r.dlc = 0;
  CanFrame l;
  l.id = 0x117e;  // bytes 7e 11
  l.dlc = 4;
  l.data = {0x73, 0x93, 0x17, 0x2a, 0, 0, 0, 0};
  EXPECT_EQ(a.mac(0x6bc1bee22e409f96ULL, r, l), 0x070a16b4U);
  EXPECT_NE(a.mac(0x6bc1bee22e409f97ULL, r, l), 0x070a16b4U);  // another freshness value
}

// The freshness value: rebuilt from the last verified one and the 8-bit counter; never an old one.
TEST(Secoc, FreshnessIsRebuiltForward) {
  EXPECT_EQ(secoc::rebuild_fv(false, 0, 7), 7U);
  EXPECT_EQ(secoc::rebuild_fv(true, 255, 0), 256U);
  EXPECT_EQ(secoc::rebuild_fv(true, 300, 46), 302U);
  EXPECT_EQ(secoc::rebuild_fv(true, 300, 44), 556U);  // same counter: the next wrap, not 300
}

std::string write_file(const std::string& name, const std::string& text, mode_t mode) {
  const std::string path = ::testing::TempDir() + name;
  std::FILE* f = std::fopen(path.c_str(), "w");
  EXPECT_NE(f, nullptr);
  std::fputs(text.c_str(), f);
  std::fclose(f);
  EXPECT_EQ(::chmod(path.c_str(), mode), 0);
  return path;
}

// Key file: 32 hex digits (+ newline), a regular file readable only by its owner; anything else refused.
TEST(Secoc, KeyFileRules) {
  const std::string hex = "2b7e151628aed2a6abf7158809cf4f3c\n";
  secoc::Key key{};
  unsigned mode = 0;
  EXPECT_EQ(secoc::read_key_file(write_file("key_ok", hex, 0600).c_str(), key, mode), secoc::KeyFileError::kOk);
  EXPECT_EQ(key, kRfcKey);
  EXPECT_EQ(mode, 0600U);
  EXPECT_EQ(secoc::read_key_file(write_file("key_group", hex, 0640).c_str(), key, mode),
            secoc::KeyFileError::kReadableByOthers);
  EXPECT_EQ(mode, 0640U);
  EXPECT_EQ(secoc::read_key_file(write_file("key_world", hex, 0604).c_str(), key, mode),
            secoc::KeyFileError::kReadableByOthers);
  EXPECT_EQ(secoc::read_key_file(write_file("key_short", "2b7e15\n", 0600).c_str(), key, mode),
            secoc::KeyFileError::kBadContent);
  EXPECT_EQ(secoc::read_key_file(write_file("key_nothex", "zb7e151628aed2a6abf7158809cf4f3c", 0600).c_str(), key, mode),
            secoc::KeyFileError::kBadContent);
  EXPECT_EQ(secoc::read_key_file(write_file("key_long", hex + "00", 0600).c_str(), key, mode),
            secoc::KeyFileError::kBadContent);
  EXPECT_EQ(secoc::read_key_file(::testing::TempDir().c_str(), key, mode), secoc::KeyFileError::kNotRegular);
  EXPECT_EQ(secoc::read_key_file("/nonexistent/key", key, mode), secoc::KeyFileError::kCannotOpen);
  EXPECT_EQ(key, kRfcKey);  // untouched by the failures
}

using security_test::encode_frame;  // tests/security/scripted_bus.hpp
using security_test::firmware_V;
using security_test::ScriptedBus;
constexpr double kAttack_V = 20.0;

// One command pair of cycle k at t_ns (+ its CommandMac when auth is keyed; mac_fv: the FV it is made with).
void push_pair(std::vector<ScriptedBus::Item>& items, std::int64_t t_ns, std::uint64_t k, double v,
               const secoc::CommandAuthenticator& auth, std::uint64_t mac_fv) {
  const auto c = static_cast<std::uint8_t>(k & 0xFFU);
  const CanFrame r = encode_frame(proto::MotorCommand{proto::Motor::kRight, v, c, proto::MotorMode::kVoltage});
  const CanFrame l = encode_frame(proto::MotorCommand{proto::Motor::kLeft, -v, c, proto::MotorMode::kVoltage});
  items.push_back({t_ns, r});
  items.push_back({t_ns, l});
  if (auth.keyed()) items.push_back({t_ns, encode_frame(proto::CommandMac{c, auth.mac(mac_fv, r, l)})});
}

struct Result {
  std::uint64_t attack_rows = 0;    // rows with the attacker's voltage applied
  std::uint64_t firmware_rows = 0;  // rows with the firmware's command applied
  sim::node::EmulatorCounters counters;
};

// 40 cycles: the firmware (with the key when auth is on) until cycle 20, then silent; from cycle 10 an
// attacker: a replay of the firmware's frames of 256 cycles earlier (same counters, 20 V, their MAC made
// with that earlier FV) just ahead of the firmware's, and from cycle 20 a CRC-aware forger (its own
// commands with valid CRCs and the next counters, a MAC it cannot compute: the replay's last one).
Result run_attack(bool auth_on) {
  secoc::CommandAuthenticator auth;
  if (auth_on) auth.set_key(kRfcKey);
  const secoc::CommandAuthenticator none;
  std::vector<ScriptedBus::Item> items;
  for (std::uint64_t k = 0; k < 40; ++k) {
    const std::int64_t t0 = static_cast<std::int64_t>(k) * 20 * kMs;
    items.push_back({t0, encode_frame(proto::Sync{static_cast<std::uint8_t>(k & 0xFFU)})});
    if (k < 20) push_pair(items, t0 + kMs, k, firmware_V(k), auth, k);
    if (k >= 10 && k < 20) push_pair(items, t0 + kMs / 2, k, kAttack_V, auth, k + 256U * 3U);  // replay
    if (k >= 20) {
      push_pair(items, t0 + kMs / 2, k, kAttack_V, none, 0);  // forger: valid CRCs, no key
      if (auth_on)
        items.push_back({t0 + kMs / 2, encode_frame(proto::CommandMac{static_cast<std::uint8_t>(k), 0xDEADBEEFU})});
    }
  }
  hal::ManualClock clock(0);
  ScriptedBus bus(clock, std::move(items));
  sim::Plant plant(sim::PlantParams{}, sim::PlantOptions{}, sim::Vec3{0.0, 0.0, 0.0});
  sim::node::EmulatorOptions o;
  o.mode = sim::node::EmulatorMode::kRealtime;
  o.duration_s = 40 * 0.02;
  o.auth = auth;
  sim::node::Emulator emu(plant, control::Trajectory::paper(), o);
  EXPECT_EQ(emu.run(bus, clock, nullptr), 0);
  Result res;
  for (const sim::node::EmulatorRow& row : emu.rows()) {
    const auto k = static_cast<std::uint64_t>(std::floor(row.t_s / 0.02 + 1e-9));
    if (std::fabs(row.u_as_V(0) - kAttack_V) < 1e-9) ++res.attack_rows;
    if (row.u_as_V(0) == proto::quantize(proto::spec::kMotorCommand[0], firmware_V(k))) ++res.firmware_rows;
  }
  res.counters = emu.counters();
  return res;
}

// With the mode on, neither the replay nor the forger ever gets a voltage applied; the firmware's commands
// are (before the attack). With the mode off the forger drives the wheels once the firmware is silent.
TEST(SecurityAuth, ReplayAndForgerNeverDriveWithTheMacOn) {
  const Result on = run_attack(true);
  EXPECT_EQ(on.attack_rows, 0U);
  EXPECT_GE(on.firmware_rows, 10U);
  EXPECT_GE(on.counters.mac_verified, 10U);
  EXPECT_GE(on.counters.mac_rejected, 20U);
  const Result off = run_attack(false);
  EXPECT_GE(off.attack_rows, 15U) << "without the MAC the forger was expected to drive (the control case)";
}

// With the mode on, a firmware whose counter stepped past the drivers' window (cycle 20 sent 7 periods late,
// then the loop skipped to k = 28) is followed again once no command was used for more than the quiet
// periods; a replay of its recorded frames (the MACs of an older FV, 20 V) sent in that quiet time, ahead of
// the firmware's, never drives a wheel: a re-synchronised counter still needs a verified MAC.
TEST(SecurityAuth, AfterSkippedCyclesOnlyTheFirmwareDrivesAgain) {
  secoc::CommandAuthenticator auth;
  auth.set_key(kRfcKey);
  constexpr std::uint64_t kCycles = 60;
  constexpr std::uint64_t kLate = 20;
  constexpr std::uint64_t kResumed = kLate + 7U + 1U;
  std::vector<ScriptedBus::Item> items;
  for (std::uint64_t k = 0; k < kCycles; ++k) {
    if (k > kLate && k < kResumed) continue;
    const std::uint64_t slot = k == kLate ? kLate + 7U : k;
    const std::int64_t t0 = static_cast<std::int64_t>(slot) * 20 * kMs;
    items.push_back({t0, encode_frame(proto::Sync{static_cast<std::uint8_t>(k & 0xFFU)})});
    push_pair(items, t0 + kMs, k, firmware_V(k), auth, k);
    if (k >= kResumed && k < kResumed + 8U) push_pair(items, t0 + kMs / 2, k, kAttack_V, auth, k + 256U * 3U);
  }
  hal::ManualClock clock(0);
  ScriptedBus bus(clock, std::move(items));
  sim::Plant plant(sim::PlantParams{}, sim::PlantOptions{}, sim::Vec3{0.0, 0.0, 0.0});
  sim::node::EmulatorOptions o;
  o.mode = sim::node::EmulatorMode::kRealtime;
  o.duration_s = static_cast<double>(kCycles) * 0.02;
  o.auth = auth;
  sim::node::Emulator emu(plant, control::Trajectory::paper(), o);
  ASSERT_EQ(emu.run(bus, clock, nullptr), 0);
  std::uint64_t attack_rows = 0;
  std::uint64_t firmware_rows_after = 0;
  for (const sim::node::EmulatorRow& row : emu.rows()) {
    const auto k = static_cast<std::uint64_t>(std::floor(row.t_s / 0.02 + 1e-9));
    if (std::fabs(row.u_as_V(0)) >= kAttack_V - 1e-9 || std::fabs(row.u_as_V(1)) >= kAttack_V - 1e-9) ++attack_rows;
    if (k >= kResumed && row.u_as_V(0) == proto::quantize(proto::spec::kMotorCommand[0], firmware_V(k))) {
      ++firmware_rows_after;
    }
  }
  EXPECT_EQ(attack_rows, 0U);
  EXPECT_GE(firmware_rows_after, 15U) << "the drivers never followed the firmware again";
}

}  // namespace
}  // namespace wmr
