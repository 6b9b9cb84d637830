// Percentiles of a stream in bounded memory (wmr-campaign summary.json, wmr-tune's objective): exact while
// the stream holds at most kExactValues finite values (the values kept, linear interpolation as numpy's
// default), beyond that a log-bucketed histogram with relative accuracy kRelativeAccuracy (a DDSketch:
// value x > 0 goes to bucket ceil(log_gamma x), gamma = (1 + a) / (1 - a); the bucket's estimate
// 2 gamma^i / (gamma + 1) is within a of every value in it). Negative values are mirrored, |x| below
// kZeroBelow counts as 0. Sketches merge by adding counts (merge(): the result equals one sketch fed both
// streams, in any order), so shards can be combined. Memory: at most kExactValues doubles, or one count per
// occupied bucket (~5000 over 1e-9 .. 1e12 at a = 0.5 %), whatever the stream's length.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

namespace wmr::campaign {

class QuantileSketch {
 public:
  static constexpr std::size_t kExactValues = 4096;
  static constexpr double kRelativeAccuracy = 0.005;
  static constexpr double kZeroBelow = 1e-12;

  void add(double x);  // a non-finite x is counted in non_finite() and left out
  void merge(const QuantileSketch& o);
  // Percentile p in [0, 100]; 0 when empty. Exact mode: numpy's linear interpolation; sketch mode: the
  // estimate of the bucket holding rank floor(p/100 (n-1)), clamped to [min, max].
  [[nodiscard]] double percentile(double p) const;
  [[nodiscard]] std::uint64_t count() const { return n_; }
  [[nodiscard]] std::uint64_t non_finite() const { return non_finite_; }
  [[nodiscard]] double max() const { return n_ == 0 ? 0.0 : max_; }
  [[nodiscard]] bool exact() const { return exact_; }
  [[nodiscard]] std::size_t buckets() const { return pos_.size() + neg_.size(); }
  // Heap bytes held (values or buckets): what the memory test measures.
  [[nodiscard]] std::size_t memory_bytes() const;

 private:
  void to_sketch();
  void add_bucket(double x, std::uint64_t count);
  [[nodiscard]] double bucket_value(int index) const;
  std::vector<double> values_;              // exact mode
  std::map<int, std::uint64_t> pos_, neg_;  // sketch mode: bucket index -> count
  std::uint64_t zeros_ = 0;
  std::uint64_t n_ = 0;
  std::uint64_t non_finite_ = 0;
  double min_ = 0.0, max_ = 0.0;
  bool exact_ = true;
  mutable bool sorted_ = true;
};

}  // namespace wmr::campaign
