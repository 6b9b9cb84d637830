// sim/node/fingerprint_watch.hpp: the emulator's judgement of ConfigFingerprint frames by their slot.
#include "sim/node/fingerprint_watch.hpp"

#include <gtest/gtest.h>

namespace {

using wmr::sim::node::FingerprintWatch;
using Settled = FingerprintWatch::Settled;
constexpr std::uint32_t kOurs = 0x1234abcdU;
constexpr std::uint32_t kSpoof = 0xdeadbeefU;
constexpr std::uint32_t kOther = 0x0badf00dU;
constexpr std::uint16_t kRate = 50;

TEST(FingerprintWatch, GenuineFramesInTheirSlotsMatch) {
  FingerprintWatch w(kOurs, 250, 0);
  EXPECT_EQ(w.on_frame(kOurs, kRate, 0), Settled::kNone);
  EXPECT_EQ(w.on_frame(kOurs, kRate, 250), Settled::kMatch);  // settles slot 0
  EXPECT_EQ(w.finish(), Settled::kMatch);
  EXPECT_EQ(w.frames(), 2U);
  EXPECT_EQ(w.mismatches(), 0U);
  EXPECT_EQ(w.unexpected(), 0U);
  EXPECT_EQ(w.last(), kOurs);
}

TEST(FingerprintWatch, SpoofsOutOfSlotAreCountedNotSeen) {
  FingerprintWatch w(kOurs, 250, 0);
  (void)w.on_frame(kOurs, kRate, 0);
  for (std::uint64_t c = 1; c < 250; c += 7) EXPECT_EQ(w.on_frame(kSpoof, kRate, c), Settled::kNone);
  EXPECT_EQ(w.on_frame(kOurs, kRate, 250), Settled::kMatch);
  EXPECT_EQ(w.finish(), Settled::kMatch);
  EXPECT_EQ(w.mismatches(), 0U);
  EXPECT_EQ(w.unexpected(), 36U);
  EXPECT_EQ(w.last(), kOurs);  // the spoof never became the last seen one
}

TEST(FingerprintWatch, SpoofAheadOfTheGenuineFrameInItsSlotRaisesNoAlarm) {
  FingerprintWatch w(kOurs, 250, 0);
  EXPECT_EQ(w.on_frame(kSpoof, kRate, 250), Settled::kNone);
  EXPECT_EQ(w.on_frame(kOurs, kRate, 250), Settled::kNone);
  EXPECT_EQ(w.finish(), Settled::kMatch);
  EXPECT_EQ(w.mismatches(), 0U);
  EXPECT_EQ(w.unexpected(), 1U);
  EXPECT_EQ(w.last(), kOurs);
}

TEST(FingerprintWatch, AGenuineMismatchIsReportedOncePerSlot) {
  FingerprintWatch w(kOurs, 250, 0);
  (void)w.on_frame(kOther, kRate, 0);
  EXPECT_EQ(w.on_frame(kOther, kRate, 250), Settled::kMismatch);
  EXPECT_EQ(w.finish(), Settled::kMismatch);
  EXPECT_EQ(w.mismatches(), 2U);
  EXPECT_EQ(w.last(), kOther);
  EXPECT_EQ(w.last_rate_hz(), kRate);
}

TEST(FingerprintWatch, RealTimeToleranceAroundTheSlot) {
  FingerprintWatch w(kOurs, 250, 5);
  (void)w.on_frame(kOurs, kRate, 3);                          // slot 0, 3 periods late
  EXPECT_EQ(w.on_frame(kSpoof, kRate, 6), Settled::kNone);    // outside the tolerance
  EXPECT_EQ(w.on_frame(kOurs, kRate, 246), Settled::kMatch);  // slot 1, 4 periods early
  EXPECT_EQ(w.finish(), Settled::kMatch);
  EXPECT_EQ(w.unexpected(), 1U);
  EXPECT_EQ(w.mismatches(), 0U);
}

TEST(FingerprintWatch, FinishWithoutFramesSettlesNothing) {
  FingerprintWatch w(kOurs, 250, 0);
  EXPECT_EQ(w.finish(), Settled::kNone);
  EXPECT_EQ(w.frames(), 0U);
}

}  // namespace
