// Unit tests of the fixed-size timing histogram (firmware/runtime/timing_stats.hpp).
#include "firmware/runtime/timing_stats.hpp"

#include <gtest/gtest.h>

namespace wmr::runtime {
namespace {

// Count, min, mean and max are exact; p99 is the upper edge of its bin.
TEST(FixedHistogram, Statistics) {
  FixedHistogram<101, 10> h;  // 10 ns bins up to 1000 ns
  for (int i = 1; i <= 100; ++i) h.add(i * 5);  // 5 .. 500 ns
  EXPECT_EQ(h.count(), 100U);
  EXPECT_EQ(h.min_ns(), 5);
  EXPECT_EQ(h.max_ns(), 500);
  EXPECT_DOUBLE_EQ(h.mean_ns(), 252.5);
  EXPECT_EQ(h.percentile_ns(0.99), 500);  // 99th value is 495, in the bin [490, 500)
  EXPECT_EQ(h.percentile_ns(0.5), 260);   // 50th value is 250, in [250, 260)
}

// Values beyond the range land in the overflow bin and percentiles there report the exact maximum.
TEST(FixedHistogram, Overflow) {
  FixedHistogram<11, 10> h;
  h.add(5);
  h.add(1'000'000);
  EXPECT_EQ(h.overflow(), 1U);
  EXPECT_EQ(h.percentile_ns(1.0), 1'000'000);
  EXPECT_EQ(h.max_ns(), 1'000'000);
}

// Negative inputs (a clock that jumped) count as zero; an empty histogram reports zeros.
TEST(FixedHistogram, NegativeAndEmpty) {
  FixedHistogram<11, 10> h;
  EXPECT_EQ(h.percentile_ns(0.99), 0);
  EXPECT_EQ(h.mean_ns(), 0.0);
  h.add(-50);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.count(), 1U);
}

}  // namespace
}  // namespace wmr::runtime
