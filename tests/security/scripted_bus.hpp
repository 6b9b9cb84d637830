// What the security tests share (native_attack_test.cpp, secoc_test.cpp): a bus whose frames "arrive" at
// scripted times of a ManualClock, the frame encoder that fails the test on a codec error, and the
// firmware's own command voltage per cycle (what an attacker's frames are told apart from).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "hal/can/can_bus.hpp"
#include "hal/clock/clock.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace wmr::security_test {

inline hal::CanFrame encode_frame(const auto& msg) {
  hal::CanFrame f;
  EXPECT_EQ(hal::protocol::encode(msg, f), hal::protocol::CodecStatus::kOk);
  return f;
}

// receive() hands out the next item whose arrival time has come (sends are dropped).
class ScriptedBus final : public hal::CanBus {
 public:
  struct Item {
    std::int64_t t_ns;
    hal::CanFrame frame;
  };
  ScriptedBus(const hal::ManualClock& clock, std::vector<Item> items) : clock_(clock), items_(std::move(items)) {
    std::stable_sort(items_.begin(), items_.end(), [](const Item& a, const Item& b) { return a.t_ns < b.t_ns; });
  }
  hal::SendResult send(const hal::CanFrame&) override { return hal::SendResult::kOk; }
  hal::ReceiveResult receive(hal::CanFrame& out, std::int64_t) override {
    if (next_ >= items_.size() || items_[next_].t_ns > clock_.now_ns()) return hal::ReceiveResult::kTimeout;
    out = items_[next_++].frame;
    return hal::ReceiveResult::kOk;
  }
  [[nodiscard]] hal::BusState state() const override { return hal::BusState::kActive; }
  [[nodiscard]] const hal::BusCounters& counters() const override { return counters_; }
  void note_dropped() override {}

 private:
  const hal::ManualClock& clock_;
  std::vector<Item> items_;
  std::size_t next_ = 0;
  hal::BusCounters counters_{};
};

// The firmware's command of cycle k (V): distinct per cycle, far from any attacker's voltage.
inline double firmware_V(std::uint64_t k) { return 1.0 + 0.01 * static_cast<double>(k); }

}  // namespace wmr::security_test
