// Zero heap use in the firmware's 50 Hz cycle (firmware/runtime FirmwareCycle::process: decode frames,
// freshness, controller step, supervisor, encode commands and telemetry): 10,000 closed-loop cycles
// over encoded CAN frames after start-up, including pose dropouts, a driver fault and malformed frames,
// with the counting allocator (alloc_counter.cpp). Built when firmware/runtime exists.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <span>

#include "firmware/runtime/firmware_cycle.hpp"
#include "tests/cross/kinematic_loop.hpp"
#include "tests/support/alloc_counter.hpp"

namespace {

namespace proto = wmr::hal::protocol;
using wmr::hal::CanFrame;
using wmr::runtime::CycleConfig;
using wmr::runtime::FirmwareCycle;
using wmr::runtime::kMaxFramesOut;

constexpr int kCycles = 10000;

// The frames the drivers and the localisation send for cycle k, written into a fixed buffer.
// Every 1000 cycles: 5 cycles without pose (the supervisor stops, the controller is reset on resume);
// every 777 cycles: a driver fault bit for one cycle; every 97 cycles: a frame with a wrong DLC.
// applied_V: the previous cycle's command, which healthy drivers report in MotorStatus.
std::size_t frames_for(int k, const wmr::cross::KinematicPlant& plant, const wmr::control::Vec2& applied_V,
                       std::array<CanFrame, 8>& buf) {
  const auto c = static_cast<std::uint8_t>(k & 0xFF);
  std::size_t n = 0;
  auto put = [&](const auto& msg) {
    if (proto::encode(msg, buf[n]) == proto::CodecStatus::kOk) ++n;
  };
  put(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational});
  put(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational});
  if (k % 1000 >= 5) {
    put(proto::PoseXY{plant.pose()(0), plant.pose()(1), c});
    put(proto::PoseHeading{plant.pose()(2), c, 100});
  }
  const std::uint8_t fault = (k % 777 == 0) ? proto::kFaultOvertemperature : std::uint8_t{0};
  put(proto::MotorStatus{proto::Motor::kRight, 0, applied_V(0), fault, c});
  put(proto::MotorStatus{proto::Motor::kLeft, 0, applied_V(1), 0, c});
  if (k % 97 == 0 && n > 0) {
    buf[n] = buf[n - 1];
    buf[n].dlc = 3;  // malformed: rejected and counted
    ++n;
  }
  return n;
}

// 10,000 cycles of FirmwareCycle::process after the first one: no allocation, the robot really drove.
TEST(ZeroHeapRuntime, TenThousandFirmwareCyclesWithoutAllocation) {
  FirmwareCycle cycle{CycleConfig{}};
  wmr::cross::KinematicPlant plant({}, wmr::control::Vec3{2.0, 4.0, 0.2});
  std::array<CanFrame, 8> in{};
  std::array<CanFrame, kMaxFramesOut> out{};
  wmr::control::Vec2 applied_V = wmr::control::Vec2::Zero();

  auto one_cycle = [&](int k) {
    const std::size_t n_in = frames_for(k, plant, applied_V, in);
    const std::size_t n_out = cycle.process(static_cast<std::uint64_t>(k), std::span<const CanFrame>(in.data(), n_in),
                                            std::span<CanFrame>(out));
    wmr::control::Vec2 u_V = wmr::control::Vec2::Zero();
    proto::DecodeCounters dc;
    for (std::size_t i = 0; i < n_out; ++i) {
      proto::MotorCommand cmd;
      if (proto::decode(out[i], cmd, dc) == proto::CodecStatus::kOk && cmd.mode == proto::MotorMode::kVoltage) {
        u_V(cmd.motor == proto::Motor::kRight ? 0 : 1) = cmd.voltage_V;
      }
    }
    plant.advance(cycle.config().period_s, u_V);
    applied_V = u_V;
  };

  one_cycle(0);  // start-up
  const auto before = wmr::test_support::alloc_counts();
  for (int k = 1; k <= kCycles; ++k) one_cycle(k);
  const auto after = wmr::test_support::alloc_counts();

  EXPECT_EQ(after.allocations - before.allocations, 0u) << (after.bytes - before.bytes) << " bytes allocated";
  EXPECT_EQ(after.frees - before.frees, 0u);
  const auto& cnt = cycle.counters();
  EXPECT_EQ(cnt.cycles, static_cast<std::uint64_t>(kCycles + 1));
  EXPECT_GT(cnt.commands_enabled, static_cast<std::uint64_t>(kCycles * 9 / 10));  // driving most of the time
  EXPECT_LT(cnt.commands_enabled, static_cast<std::uint64_t>(kCycles));           // and stopped in the dropouts
  EXPECT_GT(cnt.controller_resets, 5u);                                           // resumed after each of them
  EXPECT_GT(cnt.controller_steps, static_cast<std::uint64_t>(kCycles * 9 / 10));
  EXPECT_TRUE(plant.pose().allFinite());
}

}  // namespace
