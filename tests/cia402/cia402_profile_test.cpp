// The firmware's CANopen master (firmware/drivers/cia402_profile.*) against two emulated CiA 402 drives
// (sim/drivers/cia402_drive.*), in process, in lockstep: every start-up path (normal, SDO abort, SDO timeout,
// never boots, drive in fault at start-up -> fault reset), EMCY mid-run, heartbeat loss, quick stop, the
// statusword leaving Operation enabled, the shut-down sequence, foreign node ids.
#include "firmware/drivers/cia402_profile.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "sim/drivers/cia402_drive.hpp"
#include "tests/cia402/cia402_loop.hpp"

namespace wmr::drivers {
namespace {

namespace co = hal::canopen;
using sim::drivers::Cia402Drive;
using sim::drivers::Cia402DriveOptions;
using Frames = std::vector<hal::CanFrame>;
using test::drive_opts;
using test::kLeft;
using test::kRight;
using Loop = test::Cia402Loop;

// Normal start-up: reset communication, boot-up, 30 SDOs, NMT start, 0x06/0x07/0x0F: ready in about 38
// cycles; then each cycle one RPDO1 per drive with controlword 0x0F and the torque of u_a; the drives apply it.
TEST(Cia402Profile, NormalStartupThenTorque) {
  Loop L;
  const std::uint64_t cycles = L.until_ready();
  ASSERT_TRUE(L.master.ready()) << to_string(L.master.phase(0)) << " " << to_string(L.master.fault(0).kind) << " 0x"
                                << std::hex << L.master.fault(0).code << " " << L.master.fault(0).index;
  EXPECT_LE(cycles, 40U);
  EXPECT_GE(cycles, 34U);
  for (const Cia402Drive& d : L.drives) {
    EXPECT_EQ(d.state(), co::DriveState::kOperationEnabled);
    EXPECT_EQ(d.nmt_state(), co::NmtState::kOperational);
    EXPECT_EQ(d.od().get(co::kObjModesOfOperation, 0), 10);
    EXPECT_EQ(d.od().get(co::kObjRpdo1Comm, 2), 1);
    EXPECT_EQ(d.od().get(co::kObjTpdo1Map, 0), 3);
    EXPECT_EQ(d.od().get(co::kObjProducerHeartbeat, 0), 100);
    EXPECT_EQ(d.sdo_counters().aborts, 0U);
    EXPECT_EQ(d.sdo_counters().downloads + d.sdo_counters().uploads, kCia402SdoSteps);
  }
  EXPECT_EQ(L.master.rated_torque_mNm(0), 500U);
  L.cycle();
  ASSERT_EQ(L.sent.size(), 2U);
  const hal::CanFrame* r = L.sent_to(0x205);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(co::le16(*r, 0), co::kCwEnableOperation);
  // 6 V * 1.92 N m/V / 48 = 0.24 N m at the motor = 480 per mille of 500 mN m.
  EXPECT_EQ(static_cast<std::int16_t>(co::le16(*r, 2)), 480);
  EXPECT_DOUBLE_EQ(L.drives[0].wheel_torque_Nm(), 6.0 * 1.92);
  EXPECT_DOUBLE_EQ(L.drives[1].wheel_torque_Nm(), -3.0 * 1.92);
  L.cycle();
  const WheelHealth h = L.master.health(0, L.k - 1);
  EXPECT_TRUE(h.operational);
  EXPECT_TRUE(h.enabled);
  EXPECT_EQ(h.fault_bits, 0);
  EXPECT_EQ(h.status_age_cycles, 0U);
  EXPECT_NEAR(h.applied_V, 6.0, 1e-9);  // torque actual as its voltage equivalent
  EXPECT_EQ(L.answer, L.master.answer_mask());
  EXPECT_EQ(L.master.answer_mask(), 3U);
}

// Lockstep answer: before NMT start the cycle is complete on the localisation's PoseHeading(k).
TEST(Cia402Profile, AnswerMaskFollowsTheStartup) {
  Loop L;
  EXPECT_EQ(L.master.answer_mask(), 4U);
  for (int i = 0; i < 10; ++i) {
    L.cycle();
    EXPECT_EQ(L.answer & L.master.answer_mask(), 4U);
  }
  L.until_ready();
  EXPECT_EQ(L.master.answer_mask(), 3U);
}

// The not driving case: controlword 0x07 (disable operation), torque 0; driving again: 0x0F at once.
TEST(Cia402Profile, NotEnabledDisablesOperation) {
  Loop L;
  L.until_ready();
  L.cmd.enable = false;
  L.cycle();
  const hal::CanFrame* r = L.sent_to(0x206);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(co::le16(*r, 0), co::kCwSwitchOn);
  EXPECT_EQ(co::le16(*r, 2), 0);
  EXPECT_EQ(L.drives[1].state(), co::DriveState::kSwitchedOn);
  EXPECT_EQ(L.drives[1].wheel_torque_Nm(), 0.0);
  L.cycle();
  EXPECT_TRUE(L.master.health(1, L.k - 1).operational);  // Switched on counts as operational
  EXPECT_EQ(L.master.fault(1).kind, Cia402FaultKind::kNone);
  L.cmd.enable = true;
  L.cycle();
  EXPECT_EQ(L.drives[1].state(), co::DriveState::kOperationEnabled);
  EXPECT_NE(L.drives[1].wheel_torque_Nm(), 0.0);
  L.cycle();
  EXPECT_EQ(L.master.fault(1).kind, Cia402FaultKind::kNone);
}

// An SDO abort: fault with index, subindex and abort code; never ready; the other drive is unaffected.
TEST(Cia402Profile, SdoAbortIsAClearFault) {
  Cia402DriveOptions l = drive_opts(kLeft);
  l.sdo_abort = sim::drivers::SdoAbortInjection{true, co::kObjTpdo1Map, 3, co::kAbortPdoLength};
  Loop L(drive_opts(kRight), l);
  L.until_ready(100);
  EXPECT_FALSE(L.master.ready());
  EXPECT_EQ(L.master.phase(0), Cia402Phase::kReady);
  EXPECT_EQ(L.master.phase(1), Cia402Phase::kFailed);
  const Cia402Fault& f = L.master.fault(1);
  EXPECT_EQ(f.kind, Cia402FaultKind::kSdoAbort);
  EXPECT_EQ(f.index, co::kObjTpdo1Map);
  EXPECT_EQ(f.sub, 3);
  EXPECT_EQ(f.code, co::kAbortPdoLength);
  const WheelHealth h = L.master.health(1, L.k);
  EXPECT_NE(h.fault_bits, 0);
  EXPECT_EQ(h.fault_code, co::kAbortPdoLength);
  EXPECT_FALSE(h.operational);
  EXPECT_EQ(L.drives[1].nmt_state(), co::NmtState::kPreOperational);  // never started
}

// No SDO response: timeout fault with 0x05040000 after sdo_timeout_s (25 cycles).
TEST(Cia402Profile, SdoTimeout) {
  Loop L;
  L.drop_sdo_responses = true;
  L.until_ready(60);
  EXPECT_FALSE(L.master.ready());
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(L.master.fault(i).kind, Cia402FaultKind::kSdoTimeout);
    EXPECT_EQ(L.master.fault(i).code, co::kAbortTimeout);
    EXPECT_EQ(L.master.fault(i).index, co::kObjSyncCounterOverflow);  // the first request
    EXPECT_GE(L.master.fault(i).k, 25U);
    EXPECT_LE(L.master.fault(i).k, 28U);
  }
}

// A drive that never boots: fault "drive never booted" after boot_timeout_s (100 cycles), not before.
TEST(Cia402Profile, NeverBoots) {
  Cia402DriveOptions r = drive_opts(kRight);
  r.never_boot = true;
  Loop L(r);
  for (int i = 0; i < 90; ++i) L.cycle();
  EXPECT_EQ(L.master.phase(0), Cia402Phase::kWaitBoot);
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kNone);
  for (int i = 0; i < 20; ++i) L.cycle();
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kNeverBooted);
  EXPECT_EQ(L.master.fault(0).k, 100U);
  EXPECT_FALSE(L.master.ready());
  EXPECT_NE(L.master.health(0, L.k).fault_bits, 0);
  EXPECT_EQ(L.master.phase(1), Cia402Phase::kReady);
}

// A drive in Fault at start-up: 0x80 (rising edge) resets it, then the walk; ready with one reset.
TEST(Cia402Profile, FaultAtStartupIsReset) {
  Cia402DriveOptions r = drive_opts(kRight);
  r.fault_at_start = true;
  Loop L(r);
  bool reset_sent = false;
  while (!L.master.ready() && L.k < 100) {
    L.cycle();
    const hal::CanFrame* f = L.sent_to(0x205);
    if (f != nullptr && co::le16(*f, 0) == co::kCwFaultReset) reset_sent = true;
  }
  EXPECT_TRUE(reset_sent);
  ASSERT_TRUE(L.master.ready());
  EXPECT_EQ(L.drives[0].state(), co::DriveState::kOperationEnabled);
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kNone);
}

// EMCY mid-run: fault in the cycle it arrives, with the error code; the next RPDO disables (0x07, 0 N m).
TEST(Cia402Profile, EmcyMidRun) {
  Cia402DriveOptions l = drive_opts(kLeft);
  l.fault_at_s = 1.0;     // k = 50
  l.fault_code = 0x4210;  // excess temperature device
  Loop L(drive_opts(kRight), l);
  L.until_ready();
  while (L.k <= 50) L.cycle();  // cycle 50 ran: SYNC(50) -> EMCY
  EXPECT_EQ(L.master.fault(1).kind, Cia402FaultKind::kEmcy);
  EXPECT_EQ(L.master.fault(1).code, 0x4210U);
  EXPECT_EQ(L.master.fault(1).k, 50U);
  const WheelHealth h = L.master.health(1, 50);
  EXPECT_EQ(h.fault_code, 0x4210U);
  EXPECT_EQ(h.fault_bits, 1U << 1U);  // over-temperature
  const hal::CanFrame* f = L.sent_to(0x206);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(co::le16(*f, 0), co::kCwSwitchOn);
  EXPECT_EQ(co::le16(*f, 2), 0);
  EXPECT_EQ(L.drives[1].wheel_torque_Nm(), 0.0);
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kNone);
}

// Heartbeat loss (the producer goes silent, PDOs go on): fault after heartbeat_timeout_s (0.35 s).
TEST(Cia402Profile, HeartbeatLoss) {
  Cia402DriveOptions r = drive_opts(kRight);
  r.heartbeat_stop_s = 2.0;  // k = 100
  Loop L(r);
  L.until_ready();
  while (L.k < 100 + 15) L.cycle();
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kNone);
  while (L.k < 100 + 30) L.cycle();
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kHeartbeatLost);
  // The last heartbeat came in (95, 100] (every 5 cycles); lost when its age exceeds 18 cycles.
  EXPECT_GE(L.master.fault(0).k, 96U + 19U);
  EXPECT_LE(L.master.fault(0).k, 100U + 19U);
  EXPECT_NE(L.master.health(0, L.k).fault_bits, 0);
}

// The drive's own quick stop: Quick stop active in the statusword -> fault kQuickStop.
TEST(Cia402Profile, QuickStop) {
  Cia402DriveOptions r = drive_opts(kRight);
  r.quick_stop_at_s = 1.5;
  Loop L(r);
  L.until_ready();
  while (L.k <= 75) L.cycle();
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kQuickStop);
  EXPECT_EQ(co::decode_statusword(static_cast<std::uint16_t>(L.master.fault(0).code)),
            co::DriveState::kQuickStopActive);
  EXPECT_EQ(L.master.fault(0).k, 75U);
}

// The statusword leaves Operation enabled without a command to (another node disabled the drive).
TEST(Cia402Profile, StatuswordLeavingOperationEnabled) {
  Loop L;
  L.until_ready();
  for (int i = 0; i < 4; ++i) L.cycle();          // 0x0F over the latency window, Operation enabled confirmed
  hal::CanFrame rogue = co::std_frame(0x206, 4);  // disable voltage, as if sent by someone else
  L.to_drives(rogue);
  EXPECT_EQ(L.drives[1].state(), co::DriveState::kSwitchOnDisabled);
  const std::uint64_t k = L.k;
  L.cycle();
  EXPECT_EQ(L.master.fault(1).kind, Cia402FaultKind::kLeftOperation);
  EXPECT_EQ(L.master.fault(1).k, k);
  EXPECT_EQ(co::decode_statusword(static_cast<std::uint16_t>(L.master.fault(1).code)),
            co::DriveState::kSwitchOnDisabled);
}

// Shut-down: RPDO 0x07 + 0 N m to both, SYNC, NMT stop both; the drives end Switched on, NMT stopped, 0 N m.
TEST(Cia402Profile, Shutdown) {
  Loop L;
  L.until_ready();
  L.cycle();
  std::array<hal::CanFrame, kMaxShutdownFrames> out{};
  const std::size_t n = L.master.shutdown(L.k, out);
  ASSERT_EQ(n, 5U);
  EXPECT_EQ(out[0].id, 0x205U);
  EXPECT_EQ(out[1].id, 0x206U);
  EXPECT_EQ(out[2].id, 0x080U);
  EXPECT_EQ(out[3].id, 0x000U);
  EXPECT_EQ(out[3].data[0], 0x02);
  EXPECT_EQ(out[4].data[1], kLeft);
  for (std::size_t i = 0; i < n; ++i) L.to_drives(out[i]);
  for (const Cia402Drive& d : L.drives) {
    EXPECT_EQ(d.state(), co::DriveState::kSwitchedOn);  // disabled before the stop: no abort-connection fault
    EXPECT_EQ(d.nmt_state(), co::NmtState::kStopped);
    EXPECT_EQ(d.wheel_torque_Nm(), 0.0);
  }
}

// Frames of other nodes are not the profile's; a malformed TPDO is rejected and counted.
TEST(Cia402Profile, ForeignAndMalformedFrames) {
  Cia402Profile m(Cia402Params{});
  RxContext ctx;
  hal::protocol::DecodeCounters dc;
  hal::CanFrame emcy7 = co::std_frame(0x087, 8);
  EXPECT_FALSE(m.take(emcy7, ctx, dc));
  hal::CanFrame shortpdo = co::std_frame(0x185, 2);
  EXPECT_TRUE(m.take(shortpdo, ctx, dc));
  EXPECT_EQ(m.counters().frames_rejected, 1U);
  EXPECT_EQ(m.health(0, 0).status_age_cycles, kNeverSeen);
  hal::CanFrame ext = co::std_frame(0x185, 8);
  ext.extended = true;
  EXPECT_FALSE(m.take(ext, ctx, dc));
  EXPECT_EQ(Cia402Profile::check(Cia402Params{}), nullptr);
  Cia402Params bad;
  bad.node_id = {3, 2};
  EXPECT_NE(Cia402Profile::check(bad), nullptr);
  bad.node_id = {7, 7};
  EXPECT_NE(Cia402Profile::check(bad), nullptr);
}

// Torque scaling: per mille of the rated torque, clamped to 0x6072 and int16; SYNC counter 1..240.
TEST(Cia402Profile, TorqueScalingAndSyncCounter) {
  const Cia402Profile m(Cia402Params{});
  EXPECT_EQ(m.torque_permille(24.0, 500), 1920);   // 24 V * 1.92 N m/V / 48 = 0.96 N m of 0.5 N m rated
  EXPECT_EQ(m.torque_permille(0.001, 500), 0);     // 1 mV = 0.08 mN m at the motor: below one per mille
  EXPECT_EQ(m.torque_permille(100.0, 500), 2000);  // clamped to max torque
  EXPECT_EQ(m.torque_permille(-100.0, 500), -2000);
  EXPECT_EQ(m.torque_permille(1.0, 0), 0);
  EXPECT_EQ(Cia402Profile::sync_frame(0).data[0], 1);
  EXPECT_EQ(Cia402Profile::sync_frame(239).data[0], 240);
  EXPECT_EQ(Cia402Profile::sync_frame(240).data[0], 1);
  EXPECT_EQ(Cia402Profile::sync_frame(0).dlc, 1);
}

}  // namespace
}  // namespace wmr::drivers
