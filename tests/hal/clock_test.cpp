// Tests of hal/clock: SteadyClock is monotonic and sleeps to absolute deadlines; ManualClock jumps.
#include <gtest/gtest.h>

#include "hal/clock/clock.hpp"

using namespace wmr::hal;

// now_ns() never decreases.
TEST(SteadyClock, IsMonotonic) {
  SteadyClock c;
  std::int64_t prev = c.now_ns();
  for (int i = 0; i < 10000; ++i) {
    const std::int64_t t = c.now_ns();
    ASSERT_GE(t, prev);
    prev = t;
  }
}

// sleep_until() returns no earlier than the absolute deadline, and at once for a past deadline.
TEST(SteadyClock, SleepUntilReachesTheDeadline) {
  SteadyClock c;
  const std::int64_t deadline = c.now_ns() + 2'000'000;
  c.sleep_until(deadline);
  EXPECT_GE(c.now_ns(), deadline);
  const std::int64_t before = c.now_ns();
  c.sleep_until(before - 1'000'000'000);
  EXPECT_LT(c.now_ns() - before, 1'000'000'000);
}

// A periodic loop on absolute deadlines does not accumulate drift (each wake is after its own deadline).
TEST(SteadyClock, PeriodicAbsoluteDeadlinesDoNotDrift) {
  SteadyClock c;
  constexpr std::int64_t kPeriod_ns = 1'000'000;
  const std::int64_t t0 = c.now_ns();
  for (int k = 1; k <= 20; ++k) {
    c.sleep_until(t0 + k * kPeriod_ns);
    ASSERT_GE(c.now_ns(), t0 + k * kPeriod_ns);
  }
}

// ManualClock: time moves only when told, never backwards; sleep_until jumps and is counted.
TEST(ManualClock, MovesOnlyForwardWhenTold) {
  ManualClock c(100);
  EXPECT_EQ(c.now_ns(), 100);
  c.advance_ns(50);
  EXPECT_EQ(c.now_ns(), 150);
  c.set_ns(120);  // in the past: ignored
  EXPECT_EQ(c.now_ns(), 150);
  c.sleep_until(20'000'150);
  EXPECT_EQ(c.now_ns(), 20'000'150);
  c.sleep_until(10);
  EXPECT_EQ(c.now_ns(), 20'000'150);
  EXPECT_EQ(c.sleeps(), 2U);
  c.advance_ns(-5);
  EXPECT_EQ(c.now_ns(), 20'000'150);
}

// Both clocks are usable through the interface (the runtime takes a Clock&).
TEST(ManualClock, WorksThroughTheInterface) {
  ManualClock m;
  Clock& c = m;
  const std::int64_t t0 = c.now_ns();
  c.sleep_until(t0 + 20'000'000);
  EXPECT_EQ(c.now_ns() - t0, 20'000'000);
}
