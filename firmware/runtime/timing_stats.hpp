// Timing statistics of the real-time loop in fixed storage: count, min, mean and max (exact) and
// percentiles from a log-bucketed histogram with a bounded relative error (HdrHistogram-style).
// No heap, no exceptions. Values are nanoseconds.
//
// Buckets: a value v (>= 0) keeps its kSubBits + 1 leading binary digits. With S = 2^kSubBits,
//   shift(v) = max(0, bit_width(v) - kSubBits - 1),  bucket(v) = shift * S + (v >> shift),
// so values below 2S are counted exactly (bucket width 1) and every other bucket [lo, lo + 2^shift) has
// lo >= S 2^shift: its width is below 1/S of every value in it. percentile_ns() reports the largest value
// of the bucket holding the p-quantile q, capped by the exact maximum, so
//   q <= percentile_ns(p) < q (1 + 1/S)        (relative error < 2^-kSubBits; 6.25 % for LoopHistogram),
// and exactly q below 2S ns. Values of 2^kMaxBits ns and more go to an overflow bucket that reports the
// maximum. Bucket counts are 32-bit and saturate (at 4.3e9 samples, 2.7 years of a 50 Hz loop).
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

namespace wmr::runtime {

template <int kSubBits, int kMaxBits>
class LogHistogram {
 public:
  static_assert(kSubBits >= 1 && kMaxBits > kSubBits + 1 && kMaxBits <= 62);
  static constexpr std::uint64_t kSubBuckets = std::uint64_t{1} << kSubBits;  // S
  static constexpr std::size_t kBuckets = static_cast<std::size_t>(kMaxBits - kSubBits + 1) * kSubBuckets;
  static constexpr std::int64_t kRange_ns = std::int64_t{1} << kMaxBits;  // first value of the overflow bucket
  static constexpr double kMaxRelativeError = 1.0 / static_cast<double>(kSubBuckets);

  void add(std::int64_t value_ns) {
    const std::int64_t v = value_ns < 0 ? 0 : value_ns;
    std::uint32_t& c = v >= kRange_ns ? overflow_ : buckets_[bucket_of(static_cast<std::uint64_t>(v))];
    if (c != UINT32_MAX) ++c;
    if (count_ == 0 || v < min_) min_ = v;
    if (v > max_) max_ = v;
    sum_ += static_cast<double>(v);
    ++count_;
  }

  [[nodiscard]] std::uint64_t count() const { return count_; }
  [[nodiscard]] std::int64_t min_ns() const { return min_; }
  [[nodiscard]] std::int64_t max_ns() const { return max_; }
  [[nodiscard]] double mean_ns() const { return count_ == 0 ? 0.0 : sum_ / static_cast<double>(count_); }
  // The p-quantile (0 < p <= 1: the smallest recorded q with at least p * count values <= q), reported as
  // the largest value of its bucket capped by the exact maximum (error bound above); p <= 0 gives min.
  [[nodiscard]] std::int64_t percentile_ns(double p) const {
    if (count_ == 0) return 0;
    if (!(p > 0.0)) return min_;
    const double target = p * static_cast<double>(count_);
    std::uint64_t acc = 0;
    for (std::size_t i = 0; i < kBuckets; ++i) {
      acc += buckets_[i];
      if (buckets_[i] != 0 && static_cast<double>(acc) >= target) {
        const std::int64_t top = bucket_last_value(i);
        return top < max_ ? top : max_;
      }
    }
    return max_;  // in the overflow bucket (or p > 1)
  }
  [[nodiscard]] std::uint64_t overflow() const { return overflow_; }

  // Bucket arithmetic (public for the tests).
  [[nodiscard]] static constexpr std::size_t bucket_of(std::uint64_t v) {
    const int width = static_cast<int>(std::bit_width(v));
    const int shift = width > kSubBits + 1 ? width - kSubBits - 1 : 0;
    return static_cast<std::size_t>(static_cast<std::uint64_t>(shift) * kSubBuckets + (v >> shift));
  }
  [[nodiscard]] static constexpr std::int64_t bucket_first_value(std::size_t i) {
    const std::uint64_t shift = i < 2 * kSubBuckets ? 0 : i / kSubBuckets - 1;
    return static_cast<std::int64_t>((i - shift * kSubBuckets) << shift);
  }
  [[nodiscard]] static constexpr std::int64_t bucket_last_value(std::size_t i) {
    const std::uint64_t shift = i < 2 * kSubBuckets ? 0 : i / kSubBuckets - 1;
    return bucket_first_value(i) + static_cast<std::int64_t>((std::uint64_t{1} << shift) - 1);
  }

 private:
  std::array<std::uint32_t, kBuckets> buckets_{};
  std::uint32_t overflow_ = 0;
  std::uint64_t count_ = 0;
  std::int64_t min_ = 0;
  std::int64_t max_ = 0;
  double sum_ = 0.0;
};

// 16 sub-buckets per octave (percentiles within 6.25 %, exact below 32 ns), up to 2^30 ns = 1.07 s (50
// periods at 50 Hz; beyond: the overflow bucket, reported as the exact maximum): 432 buckets, 1.7 KiB per
// histogram (was 32 per octave up to 68.7 s, 4 KiB; before that 20,001 uint64 bins of 1 us, 160 KB).
// wmr-firmware keeps three (LoopStats): 5.2 KiB of its 64 KiB static RAM budget (tools/size-report).
using LoopHistogram = LogHistogram<4, 30>;

}  // namespace wmr::runtime
