// Helpers shared by the firmware cycle tests (firmware_cycle_test.cpp, firmware_cycle_fault_test.cpp):
// the frames a healthy emulator answers with, and running one cycle. Test-only, header-only.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "firmware/runtime/firmware_cycle.hpp"

namespace wmr::runtime {
namespace {  // each test file gets its own copy (g_applied_V included)

namespace proto = hal::protocol;
using hal::CanFrame;

CanFrame enc(const auto& msg) {
  CanFrame f;
  EXPECT_EQ(proto::encode(msg, f), proto::CodecStatus::kOk);
  return f;
}

struct Inputs {
  bool pose = true;
  bool status = true;
  bool heartbeat = true;
  std::uint8_t fault_r = 0;
  std::uint8_t fault_l = 0;
  double x0_m = 1.0;
  double y0_m = 2.0;
  double phi_rad = 0.3;
};

// After editing a protected frame's bytes: a valid E2E CRC again (the edit is then the only defect).
[[maybe_unused]] void reseal(CanFrame& f) { f.data[f.dlc - 1] = proto::e2e::frame_crc(f.id, f.data.data(), f.dlc); }

// What a healthy driver applies: the previous cycle's command (run() records it), reported in MotorStatus.
std::array<double, 2> g_applied_V{0.0, 0.0};

// The frames an emulator answers with for cycle k.
std::vector<CanFrame> frames_for(std::uint64_t k, const Inputs& in) {
  const auto c = static_cast<std::uint8_t>(k & 0xFFU);
  std::vector<CanFrame> v;
  if (in.heartbeat) {
    v.push_back(enc(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}));
    v.push_back(enc(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}));
  }
  if (in.pose) {
    v.push_back(enc(proto::PoseXY{in.x0_m, in.y0_m, c}));
    v.push_back(enc(proto::PoseHeading{in.phi_rad, c, 100}));
  }
  if (in.status) {
    v.push_back(enc(proto::MotorStatus{proto::Motor::kRight, 0, g_applied_V[0], in.fault_r, c}));
    v.push_back(enc(proto::MotorStatus{proto::Motor::kLeft, 0, g_applied_V[1], in.fault_l, c}));
  }
  return v;
}

struct Out {
  std::array<CanFrame, kMaxFramesOut> frames{};
  std::size_t n = 0;
  proto::MotorCommand right{};
  proto::MotorCommand left{};
};

Out run(FirmwareCycle& cycle, std::uint64_t k, const std::vector<CanFrame>& in) {
  Out o;
  o.n = cycle.process(k, in, o.frames);
  proto::DecodeCounters dc;
  EXPECT_GE(o.n, 2U);
  EXPECT_EQ(proto::decode(o.frames[0], o.right, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(proto::decode(o.frames[1], o.left, dc), proto::CodecStatus::kOk);
  EXPECT_EQ(o.right.motor, proto::Motor::kRight);
  EXPECT_EQ(o.left.motor, proto::Motor::kLeft);
  g_applied_V = {o.right.mode == proto::MotorMode::kVoltage ? o.right.voltage_V : 0.0,
                 o.left.mode == proto::MotorMode::kVoltage ? o.left.voltage_V : 0.0};
  return o;
}

bool driving(const Out& o) {
  return o.right.mode == proto::MotorMode::kVoltage && o.left.mode == proto::MotorMode::kVoltage;
}
bool stopped(const Out& o) {
  return o.right.mode == proto::MotorMode::kOff && o.left.mode == proto::MotorMode::kOff && o.right.voltage_V == 0.0 &&
         o.left.voltage_V == 0.0;
}

}  // namespace
}  // namespace wmr::runtime
