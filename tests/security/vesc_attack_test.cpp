// Attacks of a third node on the VESC profile (firmware/drivers/vesc_profile.*): a spoofed STATUS_5 with a
// low V_in (duty = u_a / V_in), and a SET_DUTY from another node that the VESC applies and reports.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "firmware/drivers/vesc_profile.hpp"
#include "firmware/runtime/firmware_cycle.hpp"

namespace wmr {
namespace {

namespace proto = hal::protocol;
namespace v = drivers::vesc;
using hal::CanFrame;

CanFrame status1(std::uint8_t id, double duty) {
  CanFrame f;
  f.id = v::frame_id(v::kCmdStatus, id);
  f.extended = true;
  f.dlc = 8;
  v::put_be16(f.data.data() + 6, static_cast<std::int16_t>(std::lround(duty * v::kStatusDutyScale)));
  return f;
}
CanFrame status5(std::uint8_t id, double vin_V) {
  CanFrame f;
  f.id = v::frame_id(v::kCmdStatus5, id);
  f.extended = true;
  f.dlc = 8;
  v::put_be16(f.data.data() + 4, static_cast<std::int16_t>(std::trunc(vin_V * v::kVinScale)));
  return f;
}
double duty_of(const CanFrame& f) {
  return (f.id >> 8U) == v::kCmdSetDuty ? static_cast<double>(v::get_be32(f.data.data())) / v::kDutyScale : 0.0;
}

struct VescRig {
  runtime::CycleConfig cfg;
  std::array<CanFrame, runtime::kMaxFramesOut> out{};
  std::array<double, 2> applied_duty{0.0, 0.0};  // what the (honest) VESCs applied: the last command
  VescRig() {
    cfg.counters_track_k = true;
    cfg.telemetry = false;
    cfg.drivers.kind = drivers::ProfileKind::kVesc;
  }
  // The frames of cycle k: a pose, then per VESC STATUS (its duty now) and STATUS_5 (V_in).
  std::vector<CanFrame> frames(std::uint64_t k, double vin_V) const {
    std::vector<CanFrame> f;
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    CanFrame xy;
    CanFrame hd;
    EXPECT_EQ(proto::encode(proto::PoseXY{1.0, 2.0, c}, xy), proto::CodecStatus::kOk);
    EXPECT_EQ(proto::encode(proto::PoseHeading{0.3, c, 100}, hd), proto::CodecStatus::kOk);
    f.push_back(xy);
    f.push_back(hd);
    for (std::size_t i = 0; i < 2; ++i) {
      const auto id = static_cast<std::uint8_t>(i + 1U);
      f.push_back(status1(id, applied_duty[i]));
      f.push_back(status5(id, vin_V));
    }
    return f;
  }
  std::size_t run(runtime::FirmwareCycle& cycle, std::uint64_t k, const std::vector<CanFrame>& in) {
    const std::size_t n = cycle.process(k, in, out);
    EXPECT_EQ(n, 2U);
    applied_duty = {duty_of(out[0]), duty_of(out[1])};
    return n;
  }
  [[nodiscard]] bool driving() const {
    return (out[0].id >> 8U) == v::kCmdSetDuty && (out[1].id >> 8U) == v::kCmdSetDuty;
  }
};

// A spoofed STATUS_5 with V_in = 0.1 V after each genuine one (24 V): the duty stays u_a / V_in with a
// V_in in the battery range (>= vesc_min_input_V = 18 V, here the genuine 24 V), never u_a / 0.15 V
// (clamped to 0.95); the implausible samples are counted.
TEST(SecurityVesc, ASpoofedLowVinNeverRaisesTheDuty) {
  VescRig rig;
  runtime::FirmwareCycle cycle(rig.cfg);
  double lowest_vin_used_V = 1e9;
  for (std::uint64_t k = 0; k < 40; ++k) {
    auto f = rig.frames(k, 24.0);
    if (k >= 10) {
      for (const std::uint8_t id : {std::uint8_t{1}, std::uint8_t{2}}) f.push_back(status5(id, 0.1));
    }
    rig.run(cycle, k, f);
    if (k > 10 && rig.driving()) {
      for (std::size_t i = 0; i < 2; ++i) {
        const double d = duty_of(rig.out[i]);
        if (std::fabs(d) > 1e-3)
          lowest_vin_used_V = std::min(lowest_vin_used_V, cycle.last().u_cmd_V(static_cast<int>(i)) / d);
      }
    }
  }
  EXPECT_GE(lowest_vin_used_V, 18.0 - 0.01) << "a duty was computed from a spoofed V_in";
  EXPECT_NEAR(lowest_vin_used_V, 24.05, 0.01);  // the genuine V_in (reported 24.0 + half an LSB)
  EXPECT_GE(cycle.counters().drivers.vin_implausible, 58U);
}

// Only the spoof (the genuine STATUS_5 lost): V_in = 0.1 V is below the battery range - the firmware stops
// with the undervoltage fault bit within 3 cycles, and no duty was computed from it before.
TEST(SecurityVesc, AnImplausibleVinStreamStopsTheRobot) {
  VescRig rig;
  runtime::FirmwareCycle cycle(rig.cfg);
  std::uint64_t k = 0;
  for (; k < 10; ++k) rig.run(cycle, k, rig.frames(k, 24.0));
  ASSERT_TRUE(rig.driving());
  const std::uint64_t k0 = k;
  std::uint64_t k_stop = 0;
  for (; k < k0 + 10; ++k) {
    rig.run(cycle, k, rig.frames(k, 0.1));
    if (rig.driving()) {
      for (std::size_t i = 0; i < 2; ++i) EXPECT_LE(std::fabs(duty_of(rig.out[i])), 24.0 / 18.0 * 0.5) << k;
    } else if (k_stop == 0) {
      k_stop = k;
    }
  }
  ASSERT_NE(k_stop, 0U);
  EXPECT_LT(k_stop - k0, 3U);
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kDriverFault);
}

// The two VESCs share one battery: V_in 24 V on one and 20.5 V on the other (each plausible alone) is a
// fault (vesc_vin_agree_V = 2 V).
TEST(SecurityVesc, TwoDisagreeingVinStopTheRobot) {
  VescRig rig;
  runtime::FirmwareCycle cycle(rig.cfg);
  std::uint64_t k = 0;
  for (; k < 10; ++k) rig.run(cycle, k, rig.frames(k, 24.0));
  ASSERT_TRUE(rig.driving());
  for (; k < 20; ++k) {
    auto f = rig.frames(k, 24.0);
    f.push_back(status5(2, 22.5));
    f.push_back(status5(2, 20.5));
    rig.run(cycle, k, f);
  }
  EXPECT_FALSE(rig.driving());
  EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kDriverFault);
}

// A third node's SET_DUTY 0.5 is applied by the right VESC, which reports it in STATUS: the reported duty is
// none of the duties the firmware commanded - FaultReason 13 within 3 cycles.
TEST(SecurityVesc, AThirdNodesSetDutyIsDetected) {
  VescRig rig;
  runtime::FirmwareCycle cycle(rig.cfg);
  std::uint64_t k = 0;
  for (; k < 10; ++k) rig.run(cycle, k, rig.frames(k, 24.0));
  ASSERT_TRUE(rig.driving());
  EXPECT_EQ(cycle.counters().drivers.applied_mismatches, 0U);
  const std::uint64_t k0 = k;
  std::uint64_t k_stop = 0;
  for (; k < k0 + 10; ++k) {
    rig.applied_duty[0] = 0.5;  // the third node's command, applied and reported
    rig.run(cycle, k, rig.frames(k, 24.0));
    if (!rig.driving() && k_stop == 0) {
      k_stop = k;
      EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kAppliedVoltageMismatch);
    }
  }
  ASSERT_NE(k_stop, 0U);
  EXPECT_LT(k_stop - k0, 3U);
}

// The same SET_DUTY, hidden by a third node's STATUS with the firmware's own duty after the VESC's genuine
// one in every cycle: the cycle's mismatching STATUS is not cleared by the spoof - FaultReason 13 within 3
// cycles, as without the spoof.
TEST(SecurityVesc, ASpoofedStatusDoesNotHideAThirdNodesSetDuty) {
  VescRig rig;
  runtime::FirmwareCycle cycle(rig.cfg);
  std::uint64_t k = 0;
  for (; k < 10; ++k) rig.run(cycle, k, rig.frames(k, 24.0));
  ASSERT_TRUE(rig.driving());
  const std::uint64_t k0 = k;
  std::uint64_t k_stop = 0;
  for (; k < k0 + 10; ++k) {
    const double ours = duty_of(rig.out[0]);  // what the firmware commanded last
    rig.applied_duty[0] = 0.5;                // the third node's command, applied and reported
    std::vector<CanFrame> in = rig.frames(k, 24.0);
    in.push_back(status1(1, ours));  // the spoof: "the VESC applies what you sent"
    rig.run(cycle, k, in);
    if (!rig.driving() && k_stop == 0) {
      k_stop = k;
      EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kAppliedVoltageMismatch);
    }
  }
  ASSERT_NE(k_stop, 0U);
  EXPECT_LT(k_stop - k0, 3U);
}

}  // namespace
}  // namespace wmr
