// receive_spin_then_wait() (hal/can/spin_wait.hpp): the lockstep waits' bounded busy-poll. A counting bus
// and scripted clocks: how many polls, what the blocking wait is given, and that nothing can spin forever.
#include "hal/can/spin_wait.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace {

using namespace wmr::hal;

// Records every receive(timeout) call; delivers a frame on call number deliver_on (1-based, 0 = never).
class CountingBus final : public CanBus {
 public:
  SendResult send(const CanFrame&) override { return SendResult::kOk; }
  ReceiveResult receive(CanFrame& out, std::int64_t timeout_ns) override {
    timeouts.push_back(timeout_ns);
    if (deliver_on != 0 && timeouts.size() == deliver_on) {
      out = CanFrame{};
      out.id = 0x123;
      return ReceiveResult::kOk;
    }
    return result_when_empty;
  }
  BusState state() const override { return BusState::kActive; }
  const BusCounters& counters() const override { return counters_; }
  void note_dropped() override {}

  std::vector<std::int64_t> timeouts;
  std::size_t deliver_on = 0;
  ReceiveResult result_when_empty = ReceiveResult::kTimeout;

 private:
  BusCounters counters_{};
};

// A clock that moves step_ns on every now_ns() (a poll loop reads it once per poll).
class SteppingClock final : public Clock {
 public:
  explicit SteppingClock(std::int64_t step_ns) : step_(step_ns) {}
  std::int64_t now_ns() const override { return t_ += step_; }
  void sleep_until(std::int64_t deadline_ns) override { t_ = deadline_ns; }

 private:
  std::int64_t step_;
  mutable std::int64_t t_ = 0;
};

constexpr std::int64_t kUs = 1000;

// Spin 0: exactly today's behaviour, one blocking receive with the whole timeout.
TEST(SpinWait, ZeroSpinIsOneBlockingReceive) {
  CountingBus bus;
  ManualClock clock;
  CanFrame f;
  EXPECT_EQ(receive_spin_then_wait(bus, clock, f, 5000 * kUs, 0), ReceiveResult::kTimeout);
  EXPECT_EQ(bus.timeouts, std::vector<std::int64_t>{5000 * kUs});
}

// A frame that arrives while polling is returned at once, with no blocking receive.
TEST(SpinWait, FrameDuringTheSpinEndsIt) {
  CountingBus bus;
  bus.deliver_on = 3;
  SteppingClock clock(1 * kUs);
  CanFrame f;
  ASSERT_EQ(receive_spin_then_wait(bus, clock, f, 1'000'000 * kUs, 100 * kUs), ReceiveResult::kOk);
  EXPECT_EQ(f.id, 0x123U);
  EXPECT_EQ(bus.timeouts, (std::vector<std::int64_t>{0, 0, 0}));
}

// The spin lasts spin_ns by the clock, then the blocking wait gets what is left of the timeout.
TEST(SpinWait, SpinThenBlockForTheRest) {
  CountingBus bus;
  SteppingClock clock(10 * kUs);  // every poll "takes" 10 us
  CanFrame f;
  EXPECT_EQ(receive_spin_then_wait(bus, clock, f, 1000 * kUs, 100 * kUs), ReceiveResult::kTimeout);
  ASSERT_GE(bus.timeouts.size(), 2U);
  const std::size_t polls = bus.timeouts.size() - 1;
  EXPECT_EQ(polls, 10U);
  for (std::size_t i = 0; i < polls; ++i) EXPECT_EQ(bus.timeouts[i], 0) << i;
  EXPECT_EQ(bus.timeouts.back(), 1000 * kUs - 100 * kUs);
}

// A clock that stands still (ManualClock in lockstep tests) cannot make it spin forever: at most
// spin / kSpinPollMin_ns + 1 polls, then the blocking wait.
TEST(SpinWait, AStillClockEndsTheSpinByCount) {
  CountingBus bus;
  ManualClock clock(42);
  CanFrame f;
  EXPECT_EQ(receive_spin_then_wait(bus, clock, f, 1000 * kUs, 100 * kUs), ReceiveResult::kTimeout);
  const std::size_t max_polls = static_cast<std::size_t>(100 * kUs / kSpinPollMin_ns + 1);
  ASSERT_EQ(bus.timeouts.size(), max_polls + 1);
  EXPECT_EQ(bus.timeouts.back(), 1000 * kUs);
}

// The spin never outlasts the timeout, and errors end the wait at once.
TEST(SpinWait, SpinBoundedByTimeoutAndErrorsReturnAtOnce) {
  CountingBus bus;
  SteppingClock clock(10 * kUs);
  CanFrame f;
  EXPECT_EQ(receive_spin_then_wait(bus, clock, f, 30 * kUs, 10'000 * kUs), ReceiveResult::kTimeout);
  EXPECT_EQ(bus.timeouts, (std::vector<std::int64_t>{0, 0, 0, 0}));  // 3 polls use up the 30 us, then 0 left
  CountingBus bad;
  bad.result_when_empty = ReceiveResult::kError;
  EXPECT_EQ(receive_spin_then_wait(bad, clock, f, 1000 * kUs, 100 * kUs), ReceiveResult::kError);
  EXPECT_EQ(bad.timeouts.size(), 1U);
}

}  // namespace
