// The driver seam (firmware/drivers/driver_profile.hpp, driver_set.hpp): the concept DriverProfile holds for
// every profile and fails for a class that lacks a member; classify() per profile, frame by frame, and
// against the profile's own behaviour: every frame emit() / shutdown() writes is classified as the profile's
// command or reconfiguration to a configured drive, and take() returns true exactly for the frames classified
// as the profile's feedback; classify_any() (the replay guard's question) withholds at least what classify()
// calls actuating; DriverSet holds only the configured profile. Label drivers.
#include "firmware/drivers/driver_set.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "hal/protocol/canopen.hpp"
#include "hal/protocol/vesc_codec.hpp"
#include "tests/cia402/cia402_loop.hpp"

namespace wmr::drivers {
namespace {

namespace co = hal::canopen;
namespace v = hal::protocol::vesc;
using hal::CanFrame;

// Compile-time checks: every profile fulfils the contract (driver_set.hpp asserts the same), a class with one
// member missing does not.
static_assert(DriverProfile<NativeProfile>);
static_assert(DriverProfile<VescProfile>);
static_assert(DriverProfile<Cia402Profile>);

struct WithoutClassify : NativeProfile {
  using NativeProfile::NativeProfile;
  void classify() = delete;
};
static_assert(!DriverProfile<WithoutClassify>);

struct WithoutShutdown : VescProfile {
  using VescProfile::VescProfile;
  void shutdown() = delete;
};
static_assert(!DriverProfile<WithoutShutdown>);

CanFrame std_frame(std::uint32_t id, std::uint8_t dlc = 8) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}
CanFrame ext_frame(std::uint32_t id, std::uint8_t dlc = 8) {
  CanFrame f = std_frame(id, dlc);
  f.extended = true;
  return f;
}
std::string name(const FrameClass& c) { return c.name != nullptr ? c.name : "(null)"; }

void expect_class(const FrameClass& c, FrameRole role, int wheel, bool ours, const char* what) {
  EXPECT_EQ(c.role, role) << what << ": " << to_string(c.role) << " " << name(c);
  EXPECT_EQ(c.wheel, wheel) << what;
  EXPECT_EQ(c.ours, ours) << what;
  if (role == FrameRole::kUnrelated) {
    EXPECT_EQ(c.name, nullptr) << what;
  } else {
    EXPECT_NE(c.name, nullptr) << what;
  }
}

TEST(DriverProfileClassify, Native) {
  const NativeProfile p{};
  expect_class(p.classify(std_frame(0x201, 5)), FrameRole::kCommand, 0, true, "MotorCommandR");
  expect_class(p.classify(std_frame(0x202, 5)), FrameRole::kCommand, 1, true, "MotorCommandL");
  expect_class(p.classify(std_frame(0x002, 7)), FrameRole::kReconfigure, -1, false, "EStopReset");
  expect_class(p.classify(std_frame(0x181)), FrameRole::kFeedback, 0, true, "MotorStatusR");
  expect_class(p.classify(std_frame(0x182)), FrameRole::kFeedback, 1, true, "MotorStatusL");
  expect_class(p.classify(std_frame(0x701, 1)), FrameRole::kFeedback, 0, true, "HeartbeatDriverR");
  expect_class(p.classify(std_frame(0x702, 1)), FrameRole::kFeedback, 1, true, "HeartbeatDriverL");
  for (const std::uint32_t id :
       {0x001U, 0x080U, 0x300U, 0x301U, 0x380U, 0x381U, 0x382U, 0x383U, 0x203U, 0x703U, 0x704U}) {
    expect_class(p.classify(std_frame(id)), FrameRole::kUnrelated, -1, false, "not a driver frame");
  }
  expect_class(p.classify(ext_frame(0x201)), FrameRole::kUnrelated, -1, false, "29-bit 0x201");
  CanFrame rtr = std_frame(0x201, 0);
  rtr.rtr = true;
  expect_class(p.classify(rtr), FrameRole::kUnrelated, -1, false, "remote 0x201");
  CanFrame err = std_frame(0x201, 5);
  err.error = true;
  expect_class(p.classify(err), FrameRole::kUnrelated, -1, false, "error frame");
  expect_class(NativeProfile::classify_any(std_frame(0x202, 5)), FrameRole::kCommand, -1, false, "any: MotorCommandL");
  EXPECT_EQ(name(p.classify(std_frame(0x201, 5))), "MotorCommandR");
  EXPECT_EQ(name(p.classify(std_frame(0x002, 7))), "EStopReset");
}

TEST(DriverProfileClassify, Vesc) {
  VescParams params;
  params.ids = {10, 11};
  const VescProfile p(params);
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdSetDuty, 10), 4)), FrameRole::kCommand, 0, true, "SET_DUTY R");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdSetCurrent, 11), 4)), FrameRole::kCommand, 1, true,
               "SET_CURRENT L");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdSetDuty, 1), 4)), FrameRole::kCommand, -1, false,
               "SET_DUTY to another VESC");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdSetDuty, v::kBroadcastId), 4)), FrameRole::kCommand, -1, false,
               "SET_DUTY broadcast");
  expect_class(p.classify(ext_frame(v::frame_id(3, 10), 4)), FrameRole::kCommand, 0, false, "SET_RPM (not sent by us)");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdStatus, 10))), FrameRole::kFeedback, 0, true, "STATUS R");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdStatus4, 11))), FrameRole::kFeedback, 1, true, "STATUS_4 L");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdStatus5, 11))), FrameRole::kFeedback, 1, true, "STATUS_5 L");
  expect_class(p.classify(ext_frame(v::frame_id(v::kCmdStatus5, 1))), FrameRole::kFeedback, -1, false,
               "STATUS_5 of another VESC");
  expect_class(p.classify(ext_frame(v::frame_id(14, 10))), FrameRole::kFeedback, 0, false, "STATUS_2 (not decoded)");
  expect_class(p.classify(ext_frame(v::frame_id(5, 10))), FrameRole::kReconfigure, 0, false, "FILL_RX_BUFFER");
  expect_class(p.classify(ext_frame(v::frame_id(31, 11))), FrameRole::kReconfigure, 1, false, "SHUTDOWN");
  expect_class(p.classify(std_frame(0x201, 5)), FrameRole::kUnrelated, -1, false, "11-bit frame");
  // Bits above the packet byte: not a frame the profile sends or decodes (take compares id >> 8).
  expect_class(p.classify(ext_frame(0x10000U | v::frame_id(v::kCmdStatus5, 10))), FrameRole::kFeedback, -1, false,
               "STATUS_5 with bits above the packet byte");
  EXPECT_EQ(name(p.classify(ext_frame(v::frame_id(v::kCmdSetDuty, 10), 4))), "VESC SET_DUTY");
  expect_class(VescProfile::classify_any(ext_frame(v::frame_id(v::kCmdSetDuty, 10), 4)), FrameRole::kCommand, -1, false,
               "any: SET_DUTY");
}

TEST(DriverProfileClassify, Cia402) {
  Cia402Params params;  // nodes 5, 6, master 4
  const Cia402Profile p(params);
  CanFrame nmt = std_frame(co::kCobNmt, 2);
  nmt.data[0] = static_cast<std::uint8_t>(co::NmtCommand::kStart);
  nmt.data[1] = 6;
  expect_class(p.classify(nmt), FrameRole::kReconfigure, 1, true, "NMT start node 6");
  nmt.data[1] = 0;
  expect_class(p.classify(nmt), FrameRole::kReconfigure, -1, false, "NMT start all nodes");
  expect_class(p.classify(std_frame(co::kCobSync, 1)), FrameRole::kCommand, -1, false, "SYNC");
  expect_class(p.classify(std_frame(0x205, 4)), FrameRole::kCommand, 0, true, "RPDO1 node 5");
  expect_class(p.classify(std_frame(0x206, 4)), FrameRole::kCommand, 1, true, "RPDO1 node 6");
  expect_class(p.classify(std_frame(0x201, 5)), FrameRole::kCommand, -1, false, "RPDO1 node 1 (= MotorCommandR)");
  expect_class(p.classify(std_frame(0x305, 8)), FrameRole::kCommand, 0, false, "RPDO2 node 5 (disabled by us)");
  expect_class(p.classify(std_frame(0x605)), FrameRole::kReconfigure, 0, true, "SDO request node 5");
  expect_class(p.classify(std_frame(0x585)), FrameRole::kFeedback, 0, true, "SDO response node 5");
  expect_class(p.classify(std_frame(0x186)), FrameRole::kFeedback, 1, true, "TPDO1 node 6");
  expect_class(p.classify(std_frame(0x286)), FrameRole::kFeedback, 1, false, "TPDO2 node 6");
  expect_class(p.classify(std_frame(0x085)), FrameRole::kFeedback, 0, true, "EMCY node 5");
  expect_class(p.classify(std_frame(0x706, 1)), FrameRole::kFeedback, 1, true, "heartbeat node 6");
  expect_class(p.classify(std_frame(0x704, 1)), FrameRole::kReconfigure, -1, false, "the master's heartbeat");
  expect_class(p.classify(std_frame(0x703, 1)), FrameRole::kUnrelated, -1, false, "another node's heartbeat");
  expect_class(p.classify(std_frame(0x7E5)), FrameRole::kReconfigure, -1, false, "LSS request");
  expect_class(p.classify(ext_frame(0x205, 4)), FrameRole::kUnrelated, -1, false, "29-bit 0x205");
  CanFrame rtr = std_frame(0x186, 0);
  rtr.rtr = true;
  expect_class(p.classify(rtr), FrameRole::kFeedback, 1, false, "remote request of TPDO1");
  // Without a configuration: every heartbeat may be a master's that a drive consumes.
  expect_class(Cia402Profile::classify_any(std_frame(0x706, 1)), FrameRole::kReconfigure, -1, false, "any: heartbeat");
  expect_class(Cia402Profile::classify_any(std_frame(0x205, 4)), FrameRole::kCommand, -1, false, "any: RPDO1");
  EXPECT_EQ(name(p.classify(std_frame(0x605))), "CANopen SDO request");
}

// take() returns true exactly for the frames classify() calls the profile's feedback (ours).
template <typename P>
void expect_take_matches_classify(P& p, const CanFrame& f) {
  RxContext ctx;
  hal::protocol::DecodeCounters dc;
  const FrameClass c = p.classify(f);
  const bool taken = p.take(f, ctx, dc);
  EXPECT_EQ(taken, c.ours && c.role == FrameRole::kFeedback)
      << std::hex << "id 0x" << f.id << (f.extended ? " ext" : "") << (f.rtr ? " rtr" : "") << ": " << name(c);
}

std::vector<CanFrame> sweep_frames() {
  std::vector<CanFrame> fs;
  for (std::uint32_t id = 0; id <= CanFrame::kStdIdMask; ++id) {
    fs.push_back(std_frame(id));
    CanFrame r = std_frame(id, 0);
    r.rtr = true;
    fs.push_back(r);
  }
  for (std::uint32_t packet = 0; packet < 64; ++packet) {
    for (const std::uint32_t vid : {1U, 2U, 10U, 11U, 255U}) {
      fs.push_back(ext_frame(v::frame_id(packet, static_cast<std::uint8_t>(vid))));
      fs.push_back(ext_frame(0x1000000U | v::frame_id(packet, static_cast<std::uint8_t>(vid))));
    }
  }
  return fs;
}

TEST(DriverProfileClassify, TakeAcceptsExactlyTheFeedbackClassifiedAsOurs) {
  const std::vector<CanFrame> fs = sweep_frames();
  NativeProfile native{};
  VescParams vp;
  vp.ids = {10, 11};
  VescProfile vesc(vp);
  Cia402Profile cia402{Cia402Params{}};
  for (const CanFrame& f : fs) {
    expect_take_matches_classify(native, f);
    expect_take_matches_classify(vesc, f);
    expect_take_matches_classify(cia402, f);
  }
}

// Every frame a profile writes (emit in every phase, shutdown) is its own command or reconfiguration.
void expect_own_output(const FrameClass& c, const CanFrame& f, const char* profile) {
  EXPECT_TRUE(c.ours && can_actuate(c.role))
      << profile << std::hex << " id 0x" << f.id << ": " << to_string(c.role) << " " << name(c);
  EXPECT_TRUE(c.wheel == 0 || c.wheel == 1) << profile << std::hex << " id 0x" << f.id;
}

TEST(DriverProfileClassify, EveryFrameEmittedIsTheProfilesOwnCommand) {
  std::array<CanFrame, kMaxDriverFramesOut> out{};
  std::array<CanFrame, kMaxShutdownFrames> off{};
  NativeProfile native{};
  VescParams vp;
  vp.ids = {10, 11};
  VescProfile vesc(vp);
  for (std::uint64_t k = 0; k < 4; ++k) {
    const DriverCommand cmd{{1.5, -2.0}, k % 2 == 0};
    std::size_t n = native.emit(k, cmd, out);
    ASSERT_EQ(n, 2U);
    for (std::size_t i = 0; i < n; ++i) expect_own_output(native.classify(out[i]), out[i], "native");
    n = vesc.emit(k, cmd, out);
    ASSERT_EQ(n, 2U);
    for (std::size_t i = 0; i < n; ++i) expect_own_output(vesc.classify(out[i]), out[i], "vesc");
  }
  std::size_t n = native.shutdown(4, off);
  ASSERT_EQ(n, 2U);
  for (std::size_t i = 0; i < n; ++i) expect_own_output(native.classify(off[i]), off[i], "native shutdown");
  n = vesc.shutdown(4, off);
  ASSERT_EQ(n, 2U);
  for (std::size_t i = 0; i < n; ++i) expect_own_output(vesc.classify(off[i]), off[i], "vesc shutdown");

  // cia402: the whole start-up against two emulated drives (NMT, SDOs, the walk), then RPDO1s.
  test::Cia402Loop L;
  std::size_t seen = 0;
  for (int c = 0; c < 60 && !L.any_fault(); ++c) {
    L.cycle();
    for (const CanFrame& f : L.sent) {
      expect_own_output(L.master.classify(f), f, "cia402");
      ++seen;
    }
  }
  EXPECT_TRUE(L.master.ready());
  EXPECT_GT(seen, 60U);  // 30 SDOs per drive alone
  n = L.master.shutdown(L.k, off);
  ASSERT_GT(n, 0U);
  for (std::size_t i = 0; i < n; ++i) {
    const FrameClass c = L.master.classify(off[i]);
    if (off[i].id == co::kCobSync) {  // the shut-down's SYNC: a command to every drive, sent as the loop's
      EXPECT_EQ(c.role, FrameRole::kCommand);
      continue;
    }
    expect_own_output(c, off[i], "cia402 shutdown");
  }
}

// classify_any (no ids) withholds at least every frame classify calls actuating with the configured ids.
TEST(DriverProfileClassify, AnyIdsIsAtLeastAsCautiousAsTheConfiguredIds) {
  const std::vector<CanFrame> fs = sweep_frames();
  const NativeProfile native{};
  VescParams vp;
  vp.ids = {10, 11};
  const VescProfile vesc(vp);
  const Cia402Profile cia402{Cia402Params{}};
  for (const CanFrame& f : fs) {
    if (can_actuate(native.classify(f).role)) {
      EXPECT_TRUE(can_actuate(NativeProfile::classify_any(f).role)) << std::hex << f.id;
    }
    if (can_actuate(vesc.classify(f).role)) {
      EXPECT_TRUE(can_actuate(VescProfile::classify_any(f).role)) << std::hex << f.id;
    }
    if (can_actuate(cia402.classify(f).role)) {
      EXPECT_TRUE(can_actuate(Cia402Profile::classify_any(f).role)) << std::hex << f.id;
    }
  }
}

// DriverSet holds the configured profile alone and forwards to it.
TEST(DriverSet, HoldsOnlyTheConfiguredProfile) {
  EXPECT_LT(sizeof(DriverSet), sizeof(NativeProfile) + sizeof(VescProfile) + sizeof(Cia402Profile));
  EXPECT_LE(sizeof(DriverSet), sizeof(Cia402Profile) + sizeof(VescProfile));
  DriverConfig c;
  c.kind = ProfileKind::kVesc;
  c.vesc.ids = {10, 11};
  const DriverSet vs(c);
  EXPECT_EQ(vs.kind(), ProfileKind::kVesc);
  ASSERT_NE(vs.vesc(), nullptr);
  EXPECT_EQ(vs.native(), nullptr);
  EXPECT_EQ(vs.cia402(), nullptr);
  EXPECT_EQ(vs.vesc()->params().ids[1], 11);
  expect_class(vs.classify(ext_frame(v::frame_id(v::kCmdSetDuty, 11), 4)), FrameRole::kCommand, 1, true, "set vesc");
  EXPECT_EQ(vs.status_stale_cycles(99), c.vesc.status_timeout_cycles);
  c.kind = ProfileKind::kCia402;
  const DriverSet cs(c);
  EXPECT_EQ(cs.kind(), ProfileKind::kCia402);
  ASSERT_NE(cs.cia402(), nullptr);
  EXPECT_FALSE(cs.ready());
  EXPECT_EQ(cs.answer_mask(), cs.cia402()->answer_mask());
  expect_class(cs.classify(std_frame(0x205, 4)), FrameRole::kCommand, 0, true, "set cia402");
  c.kind = ProfileKind::kNative;
  const DriverSet ns(c);
  EXPECT_EQ(ns.kind(), ProfileKind::kNative);
  ASSERT_NE(ns.native(), nullptr);
  EXPECT_TRUE(ns.ready());
  EXPECT_EQ(ns.status_stale_cycles(99), 99U);
  expect_class(ns.classify(std_frame(0x205, 4)), FrameRole::kUnrelated, -1, false, "set native");
}

}  // namespace
}  // namespace wmr::drivers
