// tools/record/candump_filter.hpp against candump's rules (can-utils candump.c filter parsing) and the
// kernel's matching (net/can/af_can.c can_rcv_list_find / can_rcv_filter), case by case.
#include "tools/record/candump_filter.hpp"

#include <gtest/gtest.h>

#include <initializer_list>
#include <string>

namespace {

using namespace wmr::tools::record;

constexpr std::uint32_t kStd123 = 0x123U;
constexpr std::uint32_t kStd123Rtr = 0x123U | kRtrFlag;
constexpr std::uint32_t kExt123 = 0x123U | kEffFlag;
constexpr std::uint32_t kExt123Rtr = 0x123U | kEffFlag | kRtrFlag;
constexpr std::uint32_t kStd456 = 0x456U;

CandumpFilterSet set_of(std::initializer_list<const char*> texts) {
  CandumpFilterSet s;
  for (const char* t : texts) EXPECT_TRUE(add_candump_filter(t, s)) << t;
  return s;
}

TEST(CandumpFilter, ElevenBitIdAndMaskPassesAllFormatsOfTheId) {
  // 123:7FF: the mask has no flag bits, so EFF and RTR are not compared (candump's help example).
  const CandumpFilterSet s = set_of({"123:7FF"});
  EXPECT_TRUE(s.passes(kStd123));
  EXPECT_TRUE(s.passes(kStd123Rtr));
  EXPECT_TRUE(s.passes(kExt123));
  EXPECT_FALSE(s.passes(kStd456));
}

TEST(CandumpFilter, FlagsInTheMaskSelectStandardDataFrames) {
  const CandumpFilterSet s = set_of({"123:C00007FF"});
  EXPECT_TRUE(s.passes(kStd123));
  EXPECT_FALSE(s.passes(kStd123Rtr));
  EXPECT_FALSE(s.passes(kExt123));
}

TEST(CandumpFilter, EightDigitIdAddsEffToTheIdOnly) {
  // The issue's cases: the mask keeps its bits.
  const CandumpFilterSet rtr = set_of({"40000000:40000000"});
  EXPECT_TRUE(rtr.passes(kStd123Rtr));  // before: dropped (EFF added to the mask too)
  EXPECT_TRUE(rtr.passes(kExt123Rtr));
  EXPECT_FALSE(rtr.passes(kStd123));
  const CandumpFilterSet id = set_of({"00000123:1FFFFFFF"});
  EXPECT_TRUE(id.passes(kStd123));  // before: dropped
  EXPECT_TRUE(id.passes(kExt123));
  EXPECT_FALSE(id.passes(kStd456));
  // An 8-digit id with the EFF bit in the mask: extended frames only.
  const CandumpFilterSet ext = set_of({"00000123:9FFFFFFF"});
  EXPECT_TRUE(ext.passes(kExt123));
  EXPECT_FALSE(ext.passes(kStd123));
}

TEST(CandumpFilter, SevenDigitIdIsNotExtendedAndTheKernelKeepsSffOnly) {
  // 0000123 (7 characters): no EFF flag; a mask with EFF then is reduced to SFF bits + EFF + RTR.
  const CandumpFilterSet s = set_of({"0000123:9FFFFFFF"});
  EXPECT_TRUE(s.passes(kStd123));
  EXPECT_FALSE(s.passes(kExt123));
  EXPECT_TRUE(s.passes(0x00100123U));  // bits 11-28 are out of the reduced mask (not a real 11-bit id)
}

TEST(CandumpFilter, InvertedFilter) {
  const CandumpFilterSet s = set_of({"123~7FF"});
  EXPECT_FALSE(s.passes(kStd123));
  EXPECT_FALSE(s.passes(kExt123));
  EXPECT_TRUE(s.passes(kStd456));
  const CandumpFilterSet ext = set_of({"00000123~1FFFFFFF"});
  EXPECT_FALSE(ext.passes(kStd123));
  EXPECT_TRUE(ext.passes(kStd456));
}

TEST(CandumpFilter, AnyFilterPassesUnlessJoined) {
  const CandumpFilterSet any = set_of({"123:7FF", "456:7FF"});
  EXPECT_TRUE(any.passes(kStd123));
  EXPECT_TRUE(any.passes(kStd456));
  EXPECT_FALSE(any.passes(0x789U));
  // j: every filter must pass (CAN_RAW_JOIN_FILTERS): 100-1FF and not 123.
  const CandumpFilterSet joined = set_of({"100:700", "123~7FF", "j"});
  EXPECT_TRUE(joined.passes(0x124U));
  EXPECT_FALSE(joined.passes(kStd123));
  EXPECT_FALSE(joined.passes(kStd456));
}

TEST(CandumpFilter, ErrorFramesFollowTheErrorMaskOnly) {
  const std::uint32_t bus_off = kErrFlag | 0x40U;    // CAN_ERR_BUSOFF
  EXPECT_TRUE(set_of({"123:7FF"}).passes(bus_off));  // no #ERRMASK: recorded (wmr-record's default)
  EXPECT_TRUE(set_of({"#40"}).passes(bus_off));
  EXPECT_FALSE(set_of({"#04"}).passes(bus_off));
  EXPECT_TRUE(set_of({"#40"}).passes(kStd123));  // no id filter: every data frame
}

TEST(CandumpFilter, MalformedFiltersAreRefused) {
  CandumpFilterSet s;
  for (const char* bad : {"", "123", "123:", ":7FF", "12G:7FF", "123456789:7FF", "123:7FF0000000", "#", "#xyz"}) {
    EXPECT_FALSE(add_candump_filter(bad, s)) << bad;
  }
}

}  // namespace
