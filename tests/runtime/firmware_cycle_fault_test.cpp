// Fault tests of the firmware cycle (label fault): the applied-voltage check (FaultReason 13), E2E
// rejection of corrupt and spoofed safety frames (FaultReason 14), replayed EStopResets.
#include <gtest/gtest.h>

#include "firmware/runtime/firmware_cycle.hpp"
#include "tests/runtime/firmware_cycle_test_support.hpp"

namespace wmr::runtime {
namespace {

// Replaces the MotorStatus of the right driver in f by one reporting applied_V.
void set_applied_right(std::vector<CanFrame>& f, std::uint64_t k, double applied_V) {
  for (auto& fr : f) {
    if (fr.id == proto::kIdMotorStatusBase + 1) {
      fr = enc(proto::MotorStatus{proto::Motor::kRight, 0, applied_V, 0, static_cast<std::uint8_t>(k & 0xFFU)});
    }
  }
}

proto::FaultReasonWire wire_reason(const Out& o) {
  proto::ControllerStatus st;
  proto::DecodeCounters dc;
  EXPECT_EQ(proto::decode(o.frames[2], st, dc), proto::CodecStatus::kOk);
  return st.reason;
}

// A driver that applies something else than commanded (here +0.5 V on the right wheel): FaultReason 13 on
// the wire within 3 cycles of the first status showing it; a difference of one 1 mV LSB is not a fault.
TEST(FirmwareCycleFault, AppliedVoltageMismatchFaultsWithinThreeCycles) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 10; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  // Quantisation: 1 mV off for 20 cycles is fine.
  for (const std::uint64_t end = k + 20; k < end; ++k) {
    auto f = frames_for(k, Inputs{});
    set_applied_right(f, k, g_applied_V[0] + 0.001);
    ASSERT_TRUE(driving(run(cycle, k, f))) << k;
  }
  EXPECT_EQ(cycle.counters().applied_mismatches, 0U);
  const std::uint64_t k0 = k;
  std::uint64_t k_fault = 0;
  for (; k < k0 + 10; ++k) {
    auto f = frames_for(k, Inputs{});
    set_applied_right(f, k, g_applied_V[0] + 0.5);
    const Out o = run(cycle, k, f);
    if (k_fault == 0 && stopped(o)) {
      k_fault = k;
      EXPECT_EQ(wire_reason(o), proto::FaultReasonWire::kAppliedVoltageMismatch);
      EXPECT_EQ(static_cast<int>(wire_reason(o)), 13);
    }
    if (k_fault != 0) {
      EXPECT_TRUE(stopped(o)) << k;  // stays stopped while the driver misbehaves
    }
  }
  ASSERT_NE(k_fault, 0U);
  EXPECT_LT(k_fault - k0, 3U);
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kAppliedVoltageMismatch);
  // The driver applies what it is told again: driving resumes.
  bool resumed = false;
  for (const std::uint64_t end = k + 5; k < end; ++k)
    resumed = driving(run(cycle, k, frames_for(k, Inputs{}))) || resumed;
  EXPECT_TRUE(resumed);
  EXPECT_GT(cycle.counters().applied_checks, 30U);
}

// Pose frames with a wrong CRC beside the healthy stream: rejected and counted, never used, no fault; a
// spoofed pose with a valid CRC but a counter out of sequence is not used either.
TEST(FirmwareCycleFault, CorruptAndSpoofedPosesAreRejectedAndCounted) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 20; ++k) {
    auto f = frames_for(k, Inputs{});
    CanFrame junk = enc(proto::PoseXY{-500.0, 300.0, static_cast<std::uint8_t>((k + 1U) & 0xFFU)});
    junk.data[0] ^= 0x40U;  // corrupted: wrong CRC
    f.push_back(junk);
    // A spoofed, well-formed pair far away with a counter 100 ahead.
    const auto spoof_c = static_cast<std::uint8_t>((k + 100U) & 0xFFU);
    f.push_back(enc(proto::PoseXY{-500.0, 300.0, spoof_c}));
    f.push_back(enc(proto::PoseHeading{2.0, spoof_c, 100}));
    const Out o = run(cycle, k, f);
    if (k >= 2) {
      ASSERT_TRUE(driving(o)) << k;
    }
    ASSERT_NEAR(cycle.last().meas.phi_rad, Inputs{}.phi_rad, 1e-6) << k;  // the real pose was used
  }
  EXPECT_EQ(cycle.counters().e2e_pose_xy.wrong_crc, 20U);
  EXPECT_EQ(cycle.counters().decode.bad_crc, 20U);
  EXPECT_GE(cycle.counters().e2e_pose_xy.wrong_sequence + cycle.counters().e2e_pose_xy.resync, 19U);
  EXPECT_EQ(cycle.counters().e2e_pose_xy.ok + cycle.counters().e2e_pose_xy.initial, 20U);
}

// A pose stream whose frames all fail their check (a corrupting transceiver, a flood of spoofs):
// FaultReason 14 (E2EFailure) on the wire, and driving again once the stream is healthy.
TEST(FirmwareCycleFault, AFailingPoseStreamIsE2EFailure) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 10; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  Out o;
  for (const std::uint64_t end = k + 5; k < end; ++k) {
    auto f = frames_for(k, Inputs{});
    for (auto& fr : f) {
      if (fr.id == proto::kIdPoseXY || fr.id == proto::kIdPoseHeading) fr.data[1] ^= 0x01U;
    }
    o = run(cycle, k, f);
  }
  EXPECT_TRUE(stopped(o));
  EXPECT_EQ(wire_reason(o), proto::FaultReasonWire::kE2EFailure);
  EXPECT_EQ(static_cast<int>(wire_reason(o)), 14);
  EXPECT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  ++k;
  EXPECT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
}

// A replayed EStopReset (the frame of the reset already accepted) never resets a new EStop: the new latch has
// a new challenge nonce; the answer to it resets.
TEST(FirmwareCycleFault, AReplayedResetDoesNotReset) {
  FirmwareCycle cycle(CycleConfig{});
  std::uint64_t k = 0;
  for (; k < 5; ++k) ASSERT_TRUE(driving(run(cycle, k, frames_for(k, Inputs{}))));
  auto f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStop{proto::EStopReason::kTest, 0}));
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  proto::ResetChallenge rc;
  ASSERT_TRUE(cycle.reset_challenge(rc));
  f = frames_for(k, Inputs{});
  const CanFrame reset = enc(proto::EStopReset{7, rc.nonce});
  f.push_back(reset);
  EXPECT_TRUE(driving(run(cycle, k++, f)));
  f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStop{proto::EStopReason::kTest, 1}));
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  f = frames_for(k, Inputs{});
  f.push_back(reset);  // the same frame again
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  EXPECT_EQ(cycle.counters().resets_rejected, 1U);
  f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStopReset{8, rc.nonce}));  // a new counter, the old nonce
  EXPECT_TRUE(stopped(run(cycle, k++, f)));
  EXPECT_EQ(cycle.counters().resets_wrong_nonce, 1U);
  ASSERT_TRUE(cycle.reset_challenge(rc));
  f = frames_for(k, Inputs{});
  f.push_back(enc(proto::EStopReset{9, rc.nonce}));
  EXPECT_TRUE(driving(run(cycle, k++, f)));
}

}  // namespace
}  // namespace wmr::runtime
