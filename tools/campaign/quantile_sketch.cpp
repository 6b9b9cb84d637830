#include "tools/campaign/quantile_sketch.hpp"

#include <algorithm>
#include <cmath>

namespace wmr::campaign {

namespace {

constexpr double kGamma = (1.0 + QuantileSketch::kRelativeAccuracy) / (1.0 - QuantileSketch::kRelativeAccuracy);
const double kLogGamma = std::log(kGamma);

}  // namespace

void QuantileSketch::add(double x) {
  if (!std::isfinite(x)) {
    ++non_finite_;
    return;
  }
  min_ = n_ == 0 ? x : std::min(min_, x);
  max_ = n_ == 0 ? x : std::max(max_, x);
  ++n_;
  if (exact_) {
    if (!values_.empty() && x < values_.back()) sorted_ = false;
    values_.push_back(x);
    if (values_.size() > kExactValues) to_sketch();
    return;
  }
  add_bucket(x, 1);
}

void QuantileSketch::add_bucket(double x, std::uint64_t count) {
  const double a = std::abs(x);
  if (a < kZeroBelow) {
    zeros_ += count;
    return;
  }
  const int i = static_cast<int>(std::ceil(std::log(a) / kLogGamma));
  (x > 0.0 ? pos_ : neg_)[i] += count;
}

void QuantileSketch::to_sketch() {
  exact_ = false;
  for (const double v : values_) add_bucket(v, 1);
  std::vector<double>().swap(values_);
}

void QuantileSketch::merge(const QuantileSketch& o) {
  if (o.n_ == 0) {
    non_finite_ += o.non_finite_;
    return;
  }
  min_ = n_ == 0 ? o.min_ : std::min(min_, o.min_);
  max_ = n_ == 0 ? o.max_ : std::max(max_, o.max_);
  non_finite_ += o.non_finite_;
  if (exact_ && o.exact_ && values_.size() + o.values_.size() <= kExactValues) {
    values_.insert(values_.end(), o.values_.begin(), o.values_.end());
    sorted_ = false;
    n_ += o.n_;
    return;
  }
  if (exact_) to_sketch();
  n_ += o.n_;
  if (o.exact_) {
    for (const double v : o.values_) add_bucket(v, 1);
  } else {
    for (const auto& [i, c] : o.pos_) pos_[i] += c;
    for (const auto& [i, c] : o.neg_) neg_[i] += c;
    zeros_ += o.zeros_;
  }
}

double QuantileSketch::bucket_value(int index) const {
  return 2.0 * std::pow(kGamma, static_cast<double>(index)) / (kGamma + 1.0);
}

double QuantileSketch::percentile(double p) const {
  if (n_ == 0) return 0.0;
  if (exact_) {
    auto& v = const_cast<std::vector<double>&>(values_);
    if (!sorted_) {
      std::sort(v.begin(), v.end());
      sorted_ = true;
    }
    const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
    const auto i = static_cast<std::size_t>(std::floor(pos));
    if (i + 1 >= v.size()) return v.back();
    const double f = pos - static_cast<double>(i);
    return v[i] + (v[i + 1] - v[i]) * f;
  }
  const auto rank = static_cast<std::uint64_t>(std::floor(p / 100.0 * static_cast<double>(n_ - 1)));
  std::uint64_t seen = 0;
  double est = max_;
  bool found = false;
  // Ascending: the most negative (largest |x| among negatives) first, then zeros, then positives.
  for (auto it = neg_.rbegin(); it != neg_.rend() && !found; ++it) {
    seen += it->second;
    if (seen > rank) {
      est = -bucket_value(it->first);
      found = true;
    }
  }
  if (!found) {
    seen += zeros_;
    if (seen > rank) {
      est = 0.0;
      found = true;
    }
  }
  for (auto it = pos_.begin(); it != pos_.end() && !found; ++it) {
    seen += it->second;
    if (seen > rank) {
      est = bucket_value(it->first);
      found = true;
    }
  }
  return std::clamp(est, min_, max_);
}

std::size_t QuantileSketch::memory_bytes() const {
  // std::map node: the value plus three pointers and a colour (libstdc++: 32 bytes of header).
  constexpr std::size_t kMapNodeBytes = 32 + sizeof(std::pair<const int, std::uint64_t>);
  return values_.capacity() * sizeof(double) + (pos_.size() + neg_.size()) * kMapNodeBytes;
}

}  // namespace wmr::campaign
