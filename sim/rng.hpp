// Deterministic random numbers for the emulator: xoshiro256** seeded through splitmix64, and a normal
// generator of our own (Marsaglia polar method), so a seed gives the same noise sequence with any
// standard library (std::normal_distribution is implementation-defined).
#pragma once

#include <cstdint>

namespace wmr::sim {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) { reseed(seed); }

  void reseed(std::uint64_t seed);

  // Next 64 raw bits (xoshiro256**).
  std::uint64_t next_u64();

  // Uniform in [0, 1) with 53 random bits.
  double uniform();

  // Standard normal N(0, 1) (Marsaglia polar method; the second value of each pair is cached).
  double normal();

  // N(0, sigma^2); sigma <= 0 returns 0 without drawing (so a noiseless run draws nothing).
  double normal(double sigma) { return sigma > 0.0 ? sigma * normal() : 0.0; }

 private:
  std::uint64_t s_[4] = {0, 0, 0, 0};
  double cached_ = 0.0;
  bool has_cached_ = false;
};

}  // namespace wmr::sim
