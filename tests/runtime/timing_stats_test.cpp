// Unit tests of the log-bucketed timing histogram (firmware/runtime/timing_stats.hpp).
#include "firmware/runtime/timing_stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace wmr::runtime {
namespace {

using Small = LogHistogram<3, 12>;  // 8 sub-buckets per octave, exact below 16, overflow from 4096

// Every value lands in a bucket whose first/last values enclose it; buckets tile [0, 2^kMaxBits).
TEST(LogHistogram, BucketsTileTheRange) {
  std::int64_t expected_first = 0;
  for (std::size_t i = 0; i < Small::kBuckets; ++i) {
    ASSERT_EQ(Small::bucket_first_value(i), expected_first) << i;
    ASSERT_GE(Small::bucket_last_value(i), Small::bucket_first_value(i));
    expected_first = Small::bucket_last_value(i) + 1;
  }
  EXPECT_EQ(expected_first, Small::kRange_ns);
  for (std::uint64_t v = 0; v < static_cast<std::uint64_t>(Small::kRange_ns); ++v) {
    const std::size_t b = Small::bucket_of(v);
    ASSERT_LT(b, Small::kBuckets);
    ASSERT_LE(Small::bucket_first_value(b), static_cast<std::int64_t>(v));
    ASSERT_GE(Small::bucket_last_value(b), static_cast<std::int64_t>(v));
  }
}

// The stated bound: a bucket is narrower than 1/S of every value in it, and exact below 2S.
TEST(LogHistogram, BucketWidthWithinRelativeBound) {
  for (std::size_t i = 0; i < LoopHistogram::kBuckets; ++i) {
    const std::int64_t lo = LoopHistogram::bucket_first_value(i);
    const std::int64_t width = LoopHistogram::bucket_last_value(i) - lo + 1;
    if (lo < 2 * static_cast<std::int64_t>(LoopHistogram::kSubBuckets)) {
      EXPECT_EQ(width, 1) << i;
    } else {
      EXPECT_LT(static_cast<double>(width - 1), LoopHistogram::kMaxRelativeError * static_cast<double>(lo)) << i;
    }
  }
  EXPECT_EQ(LoopHistogram::kBuckets, 432U);
  EXPECT_LE(sizeof(LoopHistogram), 1800U);  // under 2 KB (was 4 KB, before that 160 KB)
}

// Percentiles against the exact order statistics of a spread of values (ns .. s): q <= reported < q (1 + 1/S).
TEST(LogHistogram, PercentilesWithinErrorBound) {
  LoopHistogram h;
  std::vector<std::int64_t> values;
  std::uint64_t x = 88172645463325252ULL;  // xorshift64: a deterministic spread over 9 decades (ns .. 1 s)
  for (int i = 0; i < 20000; ++i) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    const int decade_bits = static_cast<int>(x % 31);  // up to 2^30 ns = 1.07 s, the histogram's range
    const auto v = static_cast<std::int64_t>((x >> 20) & ((std::uint64_t{1} << decade_bits) - 1));
    values.push_back(v);
    h.add(v);
  }
  std::sort(values.begin(), values.end());
  for (const double p : {0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999, 1.0}) {
    const auto rank = static_cast<std::size_t>(std::max(1.0, std::ceil(p * static_cast<double>(values.size()))));
    const std::int64_t q = values[rank - 1];
    const std::int64_t r = h.percentile_ns(p);
    EXPECT_GE(r, q) << "p = " << p;
    EXPECT_LT(static_cast<double>(r), static_cast<double>(q) * (1.0 + LoopHistogram::kMaxRelativeError) + 1.0)
        << "p = " << p;
    if (q < 2 * static_cast<std::int64_t>(LoopHistogram::kSubBuckets)) {
      EXPECT_EQ(r, q) << "p = " << p;  // exact below 2S
    }
  }
  EXPECT_EQ(h.percentile_ns(1.0), values.back());
  EXPECT_EQ(h.min_ns(), values.front());
  EXPECT_EQ(h.max_ns(), values.back());
  EXPECT_EQ(h.count(), values.size());
}

// Count, min, mean and max are exact; a percentile reports the last value of its bucket, capped by max.
TEST(LogHistogram, Statistics) {
  LoopHistogram h;
  for (int i = 1; i <= 100; ++i) h.add(i * 5);  // 5 .. 500 ns
  EXPECT_EQ(h.count(), 100U);
  EXPECT_EQ(h.min_ns(), 5);
  EXPECT_EQ(h.max_ns(), 500);
  EXPECT_DOUBLE_EQ(h.mean_ns(), 252.5);
  EXPECT_EQ(h.percentile_ns(0.99), 495);  // 99th value 495 in [480, 495] (width 16 from 256)
  EXPECT_EQ(h.percentile_ns(0.5), 255);   // 50th value 250 in [248, 255] (width 8 from 128)
  EXPECT_EQ(h.percentile_ns(0.1), 51);    // 10th value 50 in [50, 51] (width 2 from 32)
  EXPECT_EQ(h.percentile_ns(0.05), 25);   // 5th value 25: exact below 32
}

// Values beyond the range land in the overflow bucket and percentiles there report the exact maximum.
TEST(LogHistogram, Overflow) {
  Small h;
  h.add(5);
  h.add(1'000'000);
  EXPECT_EQ(h.overflow(), 1U);
  EXPECT_EQ(h.percentile_ns(1.0), 1'000'000);
  EXPECT_EQ(h.percentile_ns(0.5), 5);
  EXPECT_EQ(h.max_ns(), 1'000'000);
}

// Negative inputs (a clock that jumped) count as zero; an empty histogram reports zeros; p <= 0 gives min.
TEST(LogHistogram, NegativeEmptyAndZeroP) {
  LoopHistogram h;
  EXPECT_EQ(h.percentile_ns(0.99), 0);
  EXPECT_EQ(h.mean_ns(), 0.0);
  h.add(-50);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.count(), 1U);
  h.add(7'000'000);
  EXPECT_EQ(h.percentile_ns(0.0), 0);
  EXPECT_EQ(h.percentile_ns(0.5), 0);
  EXPECT_EQ(h.percentile_ns(1.0), 7'000'000);
}

}  // namespace
}  // namespace wmr::runtime
