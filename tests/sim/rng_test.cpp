// Rng: same seed -> same sequence; uniform in [0, 1); normal() has mean 0 and variance 1.
#include "sim/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace wmr::sim {
namespace {

TEST(Rng, SameSeedSameSequence) {  // the noise of a run depends only on the seed
  Rng a(42);
  Rng b(42);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(a.next_u64(), b.next_u64());
    ASSERT_EQ(a.normal(), b.normal());
  }
}

TEST(Rng, DifferentSeedsDiffer) {  // seeds actually change the stream
  Rng a(1);
  Rng b(2);
  int equal = 0;
  for (int i = 0; i < 100; ++i) equal += a.next_u64() == b.next_u64() ? 1 : 0;
  EXPECT_LT(equal, 2);
}

TEST(Rng, ReseedRestarts) {  // reseed() also drops a cached normal
  Rng a(7);
  const double first = a.normal();
  (void)a.normal();
  (void)a.normal();
  a.reseed(7);
  EXPECT_EQ(a.normal(), first);
}

TEST(Rng, UniformInUnitInterval) {  // uniform() stays in [0, 1) with mean 1/2
  Rng r(3);
  double sum = 0.0;
  constexpr int kN = 100000;
  for (int i = 0; i < kN; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / kN, 0.5, 0.01);
}

TEST(Rng, NormalMoments) {  // normal() is N(0, 1): mean, variance and the 1-sigma share
  Rng r(11);
  constexpr int kN = 200000;
  double s1 = 0.0, s2 = 0.0;
  int within = 0;
  for (int i = 0; i < kN; ++i) {
    const double x = r.normal();
    s1 += x;
    s2 += x * x;
    within += std::abs(x) < 1.0 ? 1 : 0;
  }
  const double mean = s1 / kN;
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(s2 / kN - mean * mean, 1.0, 0.02);
  EXPECT_NEAR(static_cast<double>(within) / kN, 0.6827, 0.005);
}

TEST(Rng, ZeroSigmaDrawsNothing) {  // a noiseless channel does not shift the other channels' noise
  Rng a(5);
  Rng b(5);
  EXPECT_EQ(a.normal(0.0), 0.0);
  EXPECT_EQ(a.normal(), b.normal());
}

}  // namespace
}  // namespace wmr::sim
