// Timing statistics of the real-time loop in fixed storage: count, min, mean, max and percentiles from
// a histogram with constant-width bins (the last bin collects everything beyond the range).
// No heap, no exceptions. Values are nanoseconds.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace wmr::runtime {

template <std::size_t kBins, std::int64_t kBinWidth_ns>
class FixedHistogram {
 public:
  static_assert(kBins >= 2 && kBinWidth_ns > 0);
  static constexpr std::int64_t kRange_ns = static_cast<std::int64_t>(kBins - 1) * kBinWidth_ns;

  void add(std::int64_t value_ns) {
    const std::int64_t v = value_ns < 0 ? 0 : value_ns;
    const std::int64_t b = v / kBinWidth_ns;
    bins_[b >= static_cast<std::int64_t>(kBins - 1) ? kBins - 1 : static_cast<std::size_t>(b)] += 1;
    if (count_ == 0 || v < min_) min_ = v;
    if (v > max_) max_ = v;
    sum_ += static_cast<double>(v);
    ++count_;
  }

  [[nodiscard]] std::uint64_t count() const { return count_; }
  [[nodiscard]] std::int64_t min_ns() const { return min_; }
  [[nodiscard]] std::int64_t max_ns() const { return max_; }
  [[nodiscard]] double mean_ns() const { return count_ == 0 ? 0.0 : sum_ / static_cast<double>(count_); }
  // Upper edge of the bin holding the p-quantile (0 < p <= 1), capped by the exact maximum; a value in
  // the overflow bin reports the maximum.
  [[nodiscard]] std::int64_t percentile_ns(double p) const {
    if (count_ == 0) return 0;
    const double target = p * static_cast<double>(count_);
    std::uint64_t acc = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      acc += bins_[i];
      if (static_cast<double>(acc) >= target) {
        if (i == kBins - 1) return max_;
        const std::int64_t edge = static_cast<std::int64_t>(i + 1) * kBinWidth_ns;
        return edge < max_ ? edge : max_;
      }
    }
    return max_;
  }
  [[nodiscard]] std::uint64_t overflow() const { return bins_[kBins - 1]; }

 private:
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t min_ = 0;
  std::int64_t max_ = 0;
  double sum_ = 0.0;
};

// 1 us bins up to 20 ms: enough resolution for execution times and period jitter of a 50 Hz loop.
using LoopHistogram = FixedHistogram<20001, 1000>;

}  // namespace wmr::runtime
