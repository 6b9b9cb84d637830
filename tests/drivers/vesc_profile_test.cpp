// The VESC driver profile (firmware/drivers/vesc_profile.*) alone, inside FirmwareCycle, and against the
// emulator's VESC node (sim/drivers/vesc_node.*). Label drivers (+ fault for the loss / clamp cases).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "firmware/drivers/vesc_profile.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "sim/drivers/vesc_node.hpp"
#include "sim/plant_params.hpp"

namespace {

using namespace wmr;
using drivers::VescParams;
using drivers::VescProfile;
using hal::CanFrame;
namespace v = drivers::vesc;
namespace proto = hal::protocol;

CanFrame status5(std::uint8_t id, double vin_V) {
  CanFrame f;
  f.id = v::frame_id(v::kCmdStatus5, id);
  f.extended = true;
  f.dlc = 8;
  v::put_be32(f.data.data(), 0);
  v::put_be16(f.data.data() + 4, static_cast<std::int16_t>(std::trunc(vin_V * v::kVinScale)));
  return f;
}
CanFrame status1(std::uint8_t id) {
  CanFrame f;
  f.id = v::frame_id(v::kCmdStatus, id);
  f.extended = true;
  f.dlc = 8;
  return f;
}
double duty_of(const CanFrame& f) { return static_cast<double>(v::get_be32(f.data.data())) / v::kDutyScale; }

// duty = u_a / V_in with V_in from STATUS_5; nominal before; wire format: 29-bit id, big-endian int32 * 1e5.
TEST(VescProfile, DutyFromStatus5AndNominalBefore) {
  VescParams p;
  p.nominal_V = 24.0;
  p.min_input_V = 12.0;  // 16 V and 20 V in the battery range
  VescProfile prof(p);
  drivers::RxContext ctx;
  proto::DecodeCounters dc;
  std::array<CanFrame, 4> out{};
  ASSERT_EQ(prof.emit(0, {{12.0, -6.0}, true}, out), 2U);
  EXPECT_TRUE(out[0].extended);
  EXPECT_EQ(out[0].id, 0x001U);  // SET_DUTY (0) << 8 | id 1
  EXPECT_EQ(out[1].id, 0x002U);
  EXPECT_EQ(out[0].dlc, 4);
  EXPECT_EQ(v::get_be32(out[0].data.data()), 50000);  // 12 / 24 = 0.5
  EXPECT_EQ(out[0].data[0], 0x00);
  EXPECT_EQ(out[0].data[1], 0x00);
  EXPECT_EQ(out[0].data[2], 0xC3);
  EXPECT_EQ(out[0].data[3], 0x50);  // 50000 = 0x0000C350, big-endian
  EXPECT_DOUBLE_EQ(duty_of(out[1]), -0.25);
  EXPECT_TRUE(prof.take(status5(1, 20.0), ctx, dc));
  EXPECT_TRUE(prof.take(status5(2, 16.0), ctx, dc));
  ASSERT_EQ(prof.emit(1, {{12.0, -6.0}, true}, out), 2U);
  EXPECT_DOUBLE_EQ(duty_of(out[0]), 0.5985);    // 12 / 20.05 (the middle of the truncated 0.1 V step)
  EXPECT_DOUBLE_EQ(duty_of(out[1]), -0.37383);  // -6 / 16.05
  const drivers::WheelHealth h = prof.health(0, 1);
  EXPECT_TRUE(h.bus_voltage_valid);
  EXPECT_DOUBLE_EQ(h.bus_voltage_V, 20.0);
}

// |duty| never exceeds max_duty; each clamp is counted.
TEST(VescProfile, DutyClamp) {
  VescParams p;
  p.max_duty = 0.8;
  p.min_input_V = 10.0;  // a 12 V battery
  VescProfile prof(p);
  drivers::RxContext ctx;
  proto::DecodeCounters dc;
  (void)prof.take(status5(1, 11.95), ctx, dc);  // reported 11.9 V -> 11.95 V used
  (void)prof.take(status5(2, 11.95), ctx, dc);
  std::array<CanFrame, 2> out{};
  ASSERT_EQ(prof.emit(0, {{24.0, -24.0}, true}, out), 2U);  // 2.0 and -2.0 asked
  EXPECT_DOUBLE_EQ(duty_of(out[0]), 0.8);
  EXPECT_DOUBLE_EQ(duty_of(out[1]), -0.8);
  EXPECT_EQ(prof.counters().duty_clamped, 2U);
  ASSERT_EQ(prof.emit(1, {{8.9625, -8.9625}, true}, out), 2U);  // 0.75: no clamp
  EXPECT_DOUBLE_EQ(duty_of(out[0]), 0.75);
  EXPECT_EQ(prof.counters().duty_clamped, 2U);
}

// Disabled: SET_CURRENT 0 (release, the wheel coasts), never a duty; shut-down the same.
TEST(VescProfile, DisableIsSetCurrentZero) {
  VescProfile prof{VescParams{}};
  std::array<CanFrame, 4> out{};
  ASSERT_EQ(prof.emit(0, {{5.0, 5.0}, false}, out), 2U);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(out[static_cast<std::size_t>(i)].id >> 8U, v::kCmdSetCurrent);
    EXPECT_EQ(v::get_be32(out[static_cast<std::size_t>(i)].data.data()), 0);
  }
  ASSERT_EQ(prof.shutdown(7, out), 2U);
  EXPECT_EQ(out[0].id, v::frame_id(v::kCmdSetCurrent, 1));
  EXPECT_EQ(out[1].id, v::frame_id(v::kCmdSetCurrent, 2));
}

// Statuses of another VESC id and 11-bit frames are ignored and counted; a bad DLC is rejected.
TEST(VescProfile, WrongIdIgnoredAndCounted) {
  VescProfile prof{VescParams{}};
  drivers::RxContext ctx;
  proto::DecodeCounters dc;
  EXPECT_FALSE(prof.take(status5(7, 11.0), ctx, dc));
  EXPECT_EQ(prof.counters().frames_foreign_id, 1U);
  EXPECT_EQ(prof.health(0, 0).status_age_cycles, drivers::kNeverSeen);
  EXPECT_DOUBLE_EQ(prof.input_voltage_V(0), 24.0);  // the nominal: the foreign V_in was not taken
  CanFrame std_frame = status5(1, 11.0);
  std_frame.extended = false;
  std_frame.id = 0x01B;  // an 11-bit frame with the same low bits
  EXPECT_FALSE(prof.take(std_frame, ctx, dc));
  EXPECT_EQ(prof.counters().frames_std_ignored, 1U);
  CanFrame short_frame = status5(1, 11.0);
  short_frame.dlc = 6;
  EXPECT_TRUE(prof.take(short_frame, ctx, dc));
  EXPECT_EQ(prof.counters().frames_rejected, 1U);
  EXPECT_DOUBLE_EQ(prof.input_voltage_V(0), 24.0);
}

// Inside FirmwareCycle: statuses stop after cycle k0 -> motors disabled (SET_CURRENT 0) within 3 cycles,
// reason driver_status_stale.
TEST(VescProfileFault, StatusLossDisablesWithinThreeCycles) {
  runtime::CycleConfig cfg;
  cfg.counters_track_k = true;
  cfg.telemetry = false;
  cfg.drivers.kind = drivers::ProfileKind::kVesc;
  runtime::FirmwareCycle cycle(cfg);
  std::array<CanFrame, runtime::kMaxFramesOut> out{};
  auto frames = [](std::uint64_t k, bool status) {
    std::vector<CanFrame> f;
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    CanFrame xy;
    CanFrame hd;
    EXPECT_EQ(proto::encode(proto::PoseXY{1.0, 2.0, c}, xy), proto::CodecStatus::kOk);
    EXPECT_EQ(proto::encode(proto::PoseHeading{0.3, c, 100}, hd), proto::CodecStatus::kOk);
    f.push_back(xy);
    f.push_back(hd);
    if (status) {
      for (const std::uint8_t id : {std::uint8_t{1}, std::uint8_t{2}}) {
        f.push_back(status1(id));
        f.push_back(status5(id, 24.0));
      }
    }
    return f;
  };
  constexpr std::uint64_t kLast = 20;  // the last cycle with statuses
  std::uint64_t first_off = 0;
  for (std::uint64_t k = 0; k < kLast + 6; ++k) {
    const std::vector<CanFrame> in = frames(k, k <= kLast);
    const std::size_t n = cycle.process(k, in, out);
    ASSERT_EQ(n, 2U);
    const bool duty = (out[0].id >> 8U) == v::kCmdSetDuty && (out[1].id >> 8U) == v::kCmdSetDuty;
    if (k > 2 && k <= kLast) {
      EXPECT_TRUE(duty) << "k " << k;
    }
    if (k > kLast && !duty && first_off == 0) {
      first_off = k;
      EXPECT_EQ(out[0].id >> 8U, v::kCmdSetCurrent);
      EXPECT_EQ(cycle.last().decision.reason, supervisor::FaultReason::kDriverStatusStale);
    }
  }
  ASSERT_GT(first_off, kLast);
  EXPECT_LE(first_off - kLast, 3U);  // within 3 cycles of the last status
}

// Battery sag: the emulated VESCs' V_in drops from 24 V to 18 V; the firmware's duty = u / V_in (STATUS_5)
// makes the plant see the commanded u_a within the quantisation (V_in 0.1 V truncated, duty 1e-5), where
// a fixed nominal 24 V would lose up to a quarter of it.
TEST(VescProfile, BatterySagCompensated) {
  sim::drivers::VescNodeOptions no;
  no.battery_V = 24.0;
  no.drain_V_per_s = 0.3;  // 24 -> 18 V over 20 s
  no.timeout_s = 1.0;
  sim::drivers::VescNode node(no, sim::PlantParams{});
  VescParams vp;
  vp.min_input_V = 12.0;  // the sag goes down to 18 V: inside the battery range
  VescProfile prof{vp};
  drivers::RxContext ctx;
  proto::DecodeCounters dc;
  std::array<CanFrame, 2> out{};
  std::vector<CanFrame> st;
  const double dt = 0.02;
  double worst_compensated = 0.0;
  double worst_nominal = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const double t = k * dt;
    st.clear();
    node.status_frames(t, {0.0, 0.0}, st);
    for (const CanFrame& f : st) (void)prof.take(f, ctx, dc);
    const double u = 10.0 * std::sin(0.05 * k) + 5.0;  // |u| <= 15 V
    ASSERT_EQ(prof.emit(static_cast<std::uint64_t>(k), {{u, -u}, true}, out), 2U);
    for (const CanFrame& f : out) ASSERT_GE(node.take(f), 0);
    node.commit(0, t);
    node.commit(1, t);
    const double applied_r = node.applied_V(0, t, 0.0);
    const double applied_l = node.applied_V(1, t, 0.0);
    // Quantisation bound: V_in reported truncated to 0.1 V, used as reported + 0.05 V (relative error
    // <= 0.05 / V_rep), duty 1e-5 LSB.
    const double v_rep = std::trunc(node.input_V() * 10.0) / 10.0;
    const double bound = std::fabs(u) * 0.05 / v_rep + 0.5e-5 * node.input_V() + 1e-12;
    EXPECT_LE(std::fabs(applied_r - u), bound) << "k " << k;
    EXPECT_LE(std::fabs(applied_l + u), bound) << "k " << k;
    worst_compensated = std::max(worst_compensated, std::fabs(applied_r - u));
    worst_nominal = std::max(worst_nominal, std::fabs(u * node.input_V() / 24.0 - u));
    node.step(t, dt, {applied_r, applied_l}, {0.0, 0.0});
  }
  EXPECT_LT(node.input_V(), 18.1);  // the sag happened
  EXPECT_LT(worst_compensated, 0.05);
  EXPECT_GT(worst_nominal, 3.0);  // without compensation: volts lost
}

}  // namespace

namespace {

// The emulated VESC's own command timeout: duty * V_in while commands come, released (coasting: the
// back-EMF, zero current) once none came for timeout_s; SET_CURRENT 0 releases at once; foreign ids ignored.
TEST(VescNode, CommandTimeoutReleasesAndForeignIdsIgnored) {
  wmr::sim::drivers::VescNodeOptions no;
  no.timeout_s = 0.5;
  no.battery_V = 20.0;
  const wmr::sim::PlantParams pp{};
  wmr::sim::drivers::VescNode node(no, pp);
  const double emf = pp.ka2_Nms_per_rad / pp.ka1_Nm_per_V;
  EXPECT_TRUE(node.released(0, 0.0));  // never commanded
  ASSERT_EQ(node.take(v::command_frame(v::kCmdSetDuty, 1, 50000)), 0);
  EXPECT_EQ(node.take(v::command_frame(v::kCmdSetDuty, 9, 90000)), -1);  // another VESC's command
  EXPECT_EQ(node.counters().foreign_id, 1U);
  node.commit(0, 1.0);
  EXPECT_DOUBLE_EQ(node.applied_V(0, 1.2, 3.0), 10.0);                          // 0.5 * 20 V
  EXPECT_DOUBLE_EQ(node.applied_V(0, 1.5, 3.0), 10.0);                          // at the timeout: still on
  EXPECT_DOUBLE_EQ(node.applied_V(0, 1.52, 3.0), emf * 3.0);                    // past it: released, coasting
  ASSERT_EQ(node.take(v::command_frame(v::kCmdSetDuty, 1, 95000 + 50000)), 0);  // 1.45 -> clamped 0.95
  node.commit(0, 2.0);
  EXPECT_DOUBLE_EQ(node.applied_V(0, 2.0, 0.0), 19.0);
  EXPECT_EQ(node.counters().duty_clamped, 1U);
  ASSERT_EQ(node.take(v::command_frame(v::kCmdSetCurrent, 1, 0)), 0);
  node.commit(0, 2.02);
  EXPECT_TRUE(node.released(0, 2.02));
  EXPECT_DOUBLE_EQ(node.applied_V(0, 2.02, -1.0), -emf);
}

}  // namespace
