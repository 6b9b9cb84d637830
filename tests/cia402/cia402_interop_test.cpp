// CiA 402 drives as they come out of the box (labels drivers, interop): the emulated drive at a stock drive's
// defaults (0x1019 = 0 with EMCY 0x8240 on a SYNC with a counter; RPDO2-4 / TPDO2-4 enabled with the
// profile's predefined mappings; heartbeat consumer in ms; answers one SYNC late on request) against the
// firmware's master: configuration (0x1019 written and read back, unused PDOs disabled), the id plan, the
// SYNC counter after missed cycles, late answers over 10,000 cycles with one-cycle gaps, every loop rate from
// 20 to 500 Hz, the heartbeat times derived from the rate (a dead firmware stops the drives), and the
// cross-checks against a second sender on the drives' ids.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "firmware/drivers/cia402_profile.hpp"
#include "firmware/drivers/cia402_sdo_client.hpp"
#include "firmware/drivers/cia402_walk.hpp"
#include "sim/drivers/cia402_drive.hpp"
#include "tests/cia402/cia402_loop.hpp"

namespace wmr::drivers {
namespace {

namespace co = hal::canopen;
using sim::drivers::Cia402Drive;
using sim::drivers::Cia402DriveOptions;
using test::drive_opts;
using test::kLeft;
using test::kRight;
using test::params_at;
using Loop = test::Cia402Loop;
using Frames = std::vector<hal::CanFrame>;

// The emulated drive alone, at its defaults: what a stock CiA 402 drive does before any master touched it.
TEST(Cia402StockDrive, DefaultsOfAStockDrive) {
  Cia402Drive d(drive_opts(kRight));
  Frames out;
  d.power_on(0.0, out);
  EXPECT_EQ(d.od().get(co::kObjSyncCounterOverflow, 0), 0);
  EXPECT_EQ(d.od().get(co::kObjCobIdSync, 0), 0x080);
  EXPECT_EQ(d.od().get(co::kObjCobIdEmcy, 0), 0x080 + kRight);
  for (std::size_t p = 0; p < co::kPdosPerDirection; ++p) {
    EXPECT_EQ(d.od().get(static_cast<std::uint16_t>(co::kObjRpdo1Comm + p), 1), co::rpdo_cob(p, kRight)) << p;
    EXPECT_EQ(d.od().get(static_cast<std::uint16_t>(co::kObjTpdo1Comm + p), 1), co::tpdo_cob(p, kRight)) << p;
  }
  EXPECT_EQ(d.od().get(0x1601, 2), co::map_entry(co::kObjModesOfOperation, 0, 8));  // RPDO2: 6040 + 6060
  d.on_frame(co::nmt(co::NmtCommand::kStart, kRight), 0.0, out);
  // A SYNC with a counter while 0x1019 = 0: EMCY 0x8240 on every one, no TPDO.
  for (int i = 0; i < 3; ++i) {
    out.clear();
    hal::CanFrame sync = co::std_frame(co::kCobSync, 1);
    sync.data[0] = static_cast<std::uint8_t>(1 + i);
    d.on_sync(sync, 0.02 * i, out);
    ASSERT_EQ(out.size(), 1U);
    EXPECT_EQ(out[0].id, 0x080U + kRight);
    EXPECT_EQ(co::le16(out[0], 0), co::kEmcySyncLength);
  }
  EXPECT_EQ(d.counters().tpdos, 0U);
  // A SYNC without data: all four TPDOs (0x185, 0x285, 0x385, 0x485).
  out.clear();
  d.on_sync(co::std_frame(co::kCobSync, 0), 0.1, out);
  ASSERT_EQ(out.size(), 4U);
  EXPECT_EQ(out[2].id, 0x385U);
  // RPDO2 (0x300 + n) at its default mapping takes a foreign frame as controlword + modes of operation, and
  // a frame longer than the mapping is processed and reported (EMCY 0x8220).
  hal::CanFrame pose_like = co::std_frame(co::rpdo_cob(1, kRight), 7);
  co::put_le16(pose_like, 0, co::kCwShutdown);
  out.clear();
  d.on_frame(pose_like, 0.1, out);
  EXPECT_EQ(d.counters().rpdos_other, 1U);
  EXPECT_EQ(d.state(), co::DriveState::kReadyToSwitchOn);  // a pose frame moved the state machine
  ASSERT_EQ(out.size(), 1U);
  EXPECT_EQ(co::le16(out[0], 0), co::kEmcyPdoLengthExceeded);
  // 0x1019: 0 or 2..240 only (CiA 301 7.5.2.22).
  EXPECT_EQ(d.od().write(co::kObjSyncCounterOverflow, 0, 1, 1), co::kAbortValueRange);
  EXPECT_EQ(d.od().write(co::kObjSyncCounterOverflow, 0, 241, 1), co::kAbortValueRange);
  EXPECT_EQ(d.od().write(co::kObjSyncCounterOverflow, 0, 240, 1), 0U);
}

// The strict drive at its defaults is driven to Operation enabled and held there by the master: 0x1019 written
// and read back, every unused PDO disabled, then no EMCY at all, the drives ignore frames on their former
// RPDO2-4 ids and send only TPDO1.
TEST(Cia402Interop, StockDrivesAtDefaultsAreDriven) {
  Loop L;
  ASSERT_LE(L.until_ready(), 60U);
  ASSERT_TRUE(L.master.ready());
  for (int i = 0; i < 500; ++i) L.cycle();
  EXPECT_FALSE(L.any_fault()) << to_string(L.master.fault(0).kind) << " " << to_string(L.master.fault(1).kind);
  EXPECT_EQ(L.emcys_after_ready, 0U);
  for (const Cia402Drive& d : L.drives) {
    const std::uint8_t n = d.options().node_id;
    EXPECT_EQ(d.state(), co::DriveState::kOperationEnabled);
    EXPECT_EQ(d.od().get(co::kObjSyncCounterOverflow, 0), co::kSyncCounterOverflow);
    for (std::size_t p = 1; p < co::kPdosPerDirection; ++p) {
      EXPECT_EQ(d.od().get(static_cast<std::uint16_t>(co::kObjRpdo1Comm + p), 1),
                co::kPdoCobIdInvalid | co::rpdo_cob(p, n));
      EXPECT_EQ(d.od().get(static_cast<std::uint16_t>(co::kObjTpdo1Comm + p), 1),
                co::kPdoCobIdInvalid | co::tpdo_cob(p, n));
    }
    EXPECT_EQ(d.counters().tpdos_other, 0U);         // TPDO2-4 never sent once operational
    EXPECT_LE(d.counters().sync_length_errors, 2U);  // only the SYNCs before 0x1019 was written
  }
  // A third node's frame on the right drive's former RPDO2 id: ignored by the configured drive.
  hal::CanFrame f = co::std_frame(co::rpdo_cob(1, kRight), 3);
  L.to_drives(f);
  EXPECT_EQ(L.drives[0].counters().rpdos_other, 0U);
  EXPECT_EQ(L.drives[0].state(), co::DriveState::kOperationEnabled);
}

// Before the configuration the drive, still at 0x1019 = 0, answers the counter SYNCs with EMCY 0x8240: the
// master ignores EMCY before ready (and the drive never became operational at the wrong setting).
TEST(Cia402Interop, SyncLengthEmcyOnlyBeforeConfiguration) {
  Loop L;
  L.until_ready();
  EXPECT_GT(L.emcys_sync_length, 0U);
  EXPECT_LE(L.emcys_sync_length, 8U);  // the two cycles before 0x1019 is written, both drives
  EXPECT_EQ(L.emcys_after_ready, 0U);
}

// 0x1019 read back with another value (a drive that keeps its own): a clear start-up fault.
TEST(Cia402Interop, SyncCounterNotTakenIsAFault) {
  Loop L;
  L.drives[1].od().set_write_hook([](std::uint16_t, std::uint8_t, std::int64_t) { return 0U; });
  // The drive accepts the write but keeps 0: emulate by resetting it after each write.
  L.drives[1].od().set_written_hook([&L](std::uint16_t i, std::uint8_t) {
    if (i == co::kObjSyncCounterOverflow) L.drives[1].od().set(i, 0, 0);
  });
  L.until_ready(100);
  EXPECT_EQ(L.master.phase(1), Cia402Phase::kFailed);
  EXPECT_EQ(L.master.fault(1).kind, Cia402FaultKind::kSyncConfig);
  EXPECT_EQ(L.master.fault(1).index, co::kObjSyncCounterOverflow);
  EXPECT_EQ(L.master.fault(1).code, 0U);
}

// The SYNC counter steps by one per SYNC (CiA 301 7.2.5.2.1), whatever cycles the real-time loop skipped;
// the same cycle again repeats the frame; it wraps from 240 to 1.
TEST(Cia402Interop, SyncCounterStepsByOnePerSync) {
  const Cia402Profile m(Cia402Params{});
  EXPECT_EQ(m.producer_sync(0).data[0], 1);
  EXPECT_EQ(m.producer_sync(0).data[0], 1);  // Sync(0) repeated (lockstep start-up)
  EXPECT_EQ(m.producer_sync(1).data[0], 2);
  EXPECT_EQ(m.producer_sync(12).data[0], 3);  // 10 cycles missed: still + 1
  EXPECT_EQ(m.producer_sync(13).data[0], 4);
  for (std::uint64_t k = 14; k < 14 + 236; ++k) (void)m.producer_sync(k);
  EXPECT_EQ(m.producer_sync(250).data[0], 1);  // 240 -> 1
  // In lockstep (no cycle skipped) it is the lockstep counter 1 + (k mod 240).
  const Cia402Profile l(Cia402Params{});
  for (std::uint64_t k = 0; k < 1000; ++k) ASSERT_EQ(l.producer_sync(k).data[0], Cia402Profile::sync_frame(k).data[0]);
}

// The id plan: node ids whose predefined connection set holds the project's frames are refused with a message
// naming the frame; the defaults and every node 5..127 are clear.
TEST(Cia402Interop, IdPlanRefusesCollidingNodes) {
  Cia402Params p;
  EXPECT_EQ(Cia402Profile::check(p), nullptr);
  p.node_id = {1, 2};
  const char* why = Cia402Profile::check(p);
  ASSERT_NE(why, nullptr);
  EXPECT_NE(std::string(why).find("PoseHeading 0x301"), std::string::npos) << why;
  std::uint32_t id = 0;
  std::uint8_t node = 0;
  for (std::uint8_t n = 1; n <= 4; ++n) {
    p.node_id = {n, 100};
    EXPECT_NE(check_id_plan(p, id, node), nullptr) << int{n};
    EXPECT_EQ(node, n);
  }
  p.node_id = {7, 2};
  ASSERT_NE(check_id_plan(p, id, node), nullptr);
  EXPECT_EQ(id, 0x382U);  // ConfigFingerprint = TPDO3 of node 2
  for (unsigned n = 5; n <= 127; ++n) {
    p.node_id = {static_cast<std::uint8_t>(n), static_cast<std::uint8_t>(n == 127 ? 126 : n + 1)};
    EXPECT_EQ(check_id_plan(p, id, node), nullptr) << n;
  }
}

// Drives that answer some SYNCs late (right: every 3rd SYNC one SYNC late; left: every 5th two SYNCs late: the
// TPDO carries the values of that many SYNCs earlier) and a firmware
// with one not-driving cycle every 37 cycles (0x07 between two runs of 0x0F): 10,000 cycles, no false fault,
// the drives stay enabled, the robot is driven.
TEST(Cia402Interop, LateAnswersWithOneCycleGapsNeverLatchAFault) {
  Cia402DriveOptions r = drive_opts(kRight);
  Cia402DriveOptions l = drive_opts(kLeft);
  r.late_every_syncs = 3;
  l.late_every_syncs = 5;
  l.late_phase_syncs = 1;
  l.late_by_syncs = 2;  // two SYNCs late
  Loop L(r, l);
  ASSERT_LT(L.until_ready(), 100U);
  std::uint64_t gaps = 0;
  for (int i = 0; i < 10000; ++i) {
    // Gaps of one cycle at every phase against the late pattern (37 is prime to 3 and 5).
    L.cmd.enable = i % 37 != 0;
    if (!L.cmd.enable) ++gaps;
    L.cycle();
    ASSERT_FALSE(L.any_fault()) << "cycle " << L.k << ": " << to_string(L.master.fault(0).kind) << " / "
                                << to_string(L.master.fault(1).kind) << " 0x" << std::hex << L.master.fault(0).code
                                << " 0x" << L.master.fault(1).code;
  }
  EXPECT_GT(gaps, 250U);
  EXPECT_GT(L.master.counters().applied_checks, 19000U);  // torque actual against the targets sent
  EXPECT_EQ(L.master.counters().applied_mismatches, 0U);
  EXPECT_GT(L.drives[0].counters().late_answers, 3000U);
  EXPECT_GT(L.drives[1].counters().late_answers, 1900U);
  EXPECT_EQ(L.drives[0].state(), co::DriveState::kOperationEnabled);
  EXPECT_EQ(L.drives[1].state(), co::DriveState::kOperationEnabled);
}

// With the late drive, a real departure from Operation enabled is still detected within the latency window.
TEST(Cia402Interop, LateDriveStillDetectsLeavingOperation) {
  Cia402DriveOptions r = drive_opts(kRight);
  r.late_every_syncs = 2;
  Loop L(r);
  L.until_ready();
  for (int i = 0; i < 10; ++i) L.cycle();
  L.to_drives(co::std_frame(co::kCobRpdo1Base + kRight, 4));  // a third node: disable voltage
  const std::uint64_t k0 = L.k;
  while (L.k < k0 + 6 && !L.any_fault()) L.cycle();
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kLeftOperation);
  EXPECT_LE(L.master.fault(0).k, k0 + 3);
}

// Every loop rate: ready, 2 s of driving without a fault, and the CANopen times written in ms from the rate:
// 0x1017 = 5 periods, 0x1016 = 3 periods (the firmware's heartbeat goes out every cycle).
class Cia402Rate : public ::testing::TestWithParam<int> {};
TEST_P(Cia402Rate, DrivenAtEveryRate) {
  const double rate = GetParam();
  const Cia402Params p = params_at(rate);
  Loop L(drive_opts(kRight), drive_opts(kLeft), p);
  const auto startup_cycles = static_cast<std::uint64_t>(3.0 * rate);  // 3 s at most
  L.until_ready(startup_cycles);
  ASSERT_TRUE(L.master.ready()) << to_string(L.master.fault(0).kind) << " phase " << to_string(L.master.phase(0));
  const auto run = static_cast<int>(2.0 * rate);
  for (int i = 0; i < run; ++i) {
    L.cmd.enable = i % 23 != 0;  // one-cycle gaps: the torque window then holds 0 and the target
    L.cycle();
    ASSERT_FALSE(L.any_applied_mismatch()) << "cycle " << L.k;
  }
  EXPECT_FALSE(L.any_fault()) << to_string(L.master.fault(0).kind) << " at k " << L.master.fault(0).k;
  EXPECT_GE(L.master.counters().applied_checks, static_cast<std::uint64_t>(2 * run));
  EXPECT_EQ(L.master.counters().applied_mismatches, 0U);
  const auto hb_ms = static_cast<std::int64_t>(std::ceil(5000.0 / rate - 1e-9));
  for (const Cia402Drive& d : L.drives) {
    EXPECT_EQ(d.state(), co::DriveState::kOperationEnabled);
    EXPECT_EQ(d.od().get(co::kObjProducerHeartbeat, 0), hb_ms);
    EXPECT_EQ(d.od().get(co::kObjConsumerHeartbeat, 1) & 0xFFFF, std::ceil(3000.0 / rate - 1e-9));
    EXPECT_EQ(d.od().get(co::kObjConsumerHeartbeat, 1) >> 16, 4);
  }
}
INSTANTIATE_TEST_SUITE_P(Rates, Cia402Rate, ::testing::Values(20, 50, 80, 100, 200, 500));

// A dead firmware (its heartbeat stops; here also its RPDOs and SYNCs: the process is gone) stops the drives
// within 3 control periods (0x1016; ms rounded up, + 1 ms of the drive's timer): 60 ms at 50 Hz, 6 ms at
// 500 Hz.
TEST_P(Cia402Rate, DeadFirmwareStopsTheDrives) {
  const double rate = GetParam();
  Loop L(drive_opts(kRight), drive_opts(kLeft), params_at(rate));
  L.until_ready(static_cast<std::uint64_t>(3.0 * rate));
  ASSERT_TRUE(L.master.ready());
  while ((L.k - 1) % test::kFirmwareHeartbeatEvery != 0) L.cycle();  // the last heartbeat went out in cycle k - 1
  const double t_last_hb = static_cast<double>(L.k - 1) * L.period_s;
  // Only the drives' timers run now (no SYNC, no frame).
  double t_stop = -1.0;
  for (int ms = 0; ms < 1000 && t_stop < 0.0; ++ms) {
    const double t = static_cast<double>(L.k) * L.period_s + ms * 1e-3;
    Frames out;
    for (Cia402Drive& d : L.drives) d.tick(t, out);
    if (L.drives[0].state() != co::DriveState::kOperationEnabled &&
        L.drives[1].state() != co::DriveState::kOperationEnabled) {
      t_stop = t;
    }
  }
  ASSERT_GT(t_stop, 0.0);
  const double limit_s = 3.0 / rate + 0.002;
  std::printf("rate %.0f Hz: drives stopped %.1f ms after the firmware's last heartbeat (limit %.1f ms)\n", rate,
              (t_stop - t_last_hb) * 1e3, limit_s * 1e3);
  EXPECT_LE(t_stop - t_last_hb, limit_s) << "rate " << rate;
  EXPECT_GT(t_stop - t_last_hb, 2.0 / rate) << "rate " << rate;  // two periods without a heartbeat are no fault
  EXPECT_EQ(L.drives[0].state(), co::DriveState::kFault);        // 0x6007 = 1: fault (EMCY 0x8130)
}

// A second sender on the drive's TPDO1 id: a spoofed "Operation enabled" after the drive's own "Quick stop
// active" in the same cycle does not hide it; a steady stream of extra TPDO1s is a fault of its own.
TEST(Cia402Interop, SpoofedOperationEnabledDoesNotHideAQuickStop) {
  Cia402DriveOptions r = drive_opts(kRight);
  r.quick_stop_at_s = 1.5;
  Loop L(r);
  L.until_ready();
  while (L.k < 100 && !L.any_fault()) {
    hal::CanFrame spoof = co::std_frame(co::kCobTpdo1Base + kRight, 8);
    co::put_le16(spoof, 0, co::statusword_of(co::DriveState::kOperationEnabled));
    if (L.t() >= 1.5) L.inject.push_back(spoof);  // after the drive's own TPDO in the same cycle
    L.cycle();
  }
  EXPECT_EQ(L.master.fault(0).kind, Cia402FaultKind::kQuickStop);
  EXPECT_LE(L.master.fault(0).k, 77U);
}

// A third node's RPDO1 (0x0F + its own target torque) after the firmware's in every cycle: the drive applies
// the last one, its torque actual 0x6077 matches none of the targets the firmware sent: applied_mismatch
// (FaultReason 13) within kTorqueMismatchTpdos TPDOs. A spoof that repeats the firmware's own target is no
// mismatch (it changes nothing).
TEST(Cia402Interop, SpoofedTargetTorqueIsDetected) {
  Loop L;
  ASSERT_LT(L.until_ready(), 100U);
  for (int i = 0; i < 20; ++i) {
    L.cycle();
    ASSERT_FALSE(L.any_applied_mismatch());
  }
  const std::uint64_t k0 = L.k;
  std::uint64_t detected_k = 0;
  while (L.k < k0 + 20 && detected_k == 0) {
    hal::CanFrame spoof = co::std_frame(co::kCobRpdo1Base + kRight, 4);
    co::put_le16(spoof, 0, co::kCwEnableOperation);
    co::put_le16(spoof, 2, static_cast<std::uint16_t>(std::int16_t{1500}));
    L.inject_drives.push_back(spoof);
    L.cycle();
    if (L.master.health(0, L.k).applied_mismatch) detected_k = L.k;
  }
  ASSERT_NE(detected_k, 0U) << "not detected";
  std::printf("spoofed RPDO1 target torque detected %llu cycles after the first spoof\n",
              static_cast<unsigned long long>(detected_k - k0));
  EXPECT_LE(detected_k - k0, kTorqueMismatchTpdos + 1U);
  EXPECT_FALSE(L.master.health(1, L.k).applied_mismatch);  // the left drive was not touched
  EXPECT_EQ(L.drives[0].od().get(co::kObjTorqueActual, 0), 1500);
  // A small offset inside the tolerance (measurement noise of a real drive) is no mismatch.
  Loop M;
  ASSERT_LT(M.until_ready(), 100U);
  for (int i = 0; i < 10; ++i) M.cycle();
  for (int i = 0; i < 30; ++i) {
    const hal::CanFrame* own = M.sent_to(co::kCobRpdo1Base + kRight);
    ASSERT_NE(own, nullptr);
    hal::CanFrame nudged = *own;
    co::put_le16(nudged, 2, static_cast<std::uint16_t>(static_cast<std::int16_t>(co::le16(*own, 2)) + 40));
    M.inject_drives.push_back(nudged);
    M.cycle();
    ASSERT_FALSE(M.any_applied_mismatch()) << i;
  }
}

// What a real drive does is no mismatch: a torque loop that lags (first-order, time constant 2 periods), one
// TPDO in three a SYNC late, a command that swings through the 0x6072 saturation, one-cycle gaps (0 and back);
// 3000 cycles at 50 Hz without a mismatching TPDO. The same lagging drive under a third node's RPDO1 is still
// caught.
TEST(Cia402Interop, TorqueLagLateAnswersAndSaturationAreNoMismatch) {
  Cia402DriveOptions r = drive_opts(kRight);
  Cia402DriveOptions l = drive_opts(kLeft);
  r.torque_time_constant_s = 2.0 * test::kPeriod_s;
  l.torque_time_constant_s = 2.0 * test::kPeriod_s;
  l.late_every_syncs = 3;
  Loop L(r, l);
  ASSERT_LT(L.until_ready(), 100U);
  std::uint64_t saturated = 0;
  for (int i = 0; i < 3000; ++i) {
    const double u_V = 30.0 * std::sin(0.01 * i);  // |u| > 25 V: the target torque clamps at 2000 per mille
    L.cmd.u_V = {u_V, -0.5 * u_V};
    L.cmd.enable = i % 37 != 0;
    if (std::fabs(L.master.torque_permille(u_V, L.master.rated_torque_mNm(0))) >= 2000) ++saturated;
    L.cycle();
    ASSERT_FALSE(L.any_applied_mismatch()) << "cycle " << L.k;
  }
  EXPECT_FALSE(L.any_fault());
  EXPECT_GT(saturated, 100U);
  EXPECT_EQ(L.master.counters().applied_mismatches, 0U);
  L.cmd.u_V = {6.0, -3.0};
  L.cmd.enable = true;
  for (int i = 0; i < 20; ++i) L.cycle();
  const std::uint64_t k0 = L.k;
  while (L.k < k0 + 20 && !L.master.health(0, L.k).applied_mismatch) {
    hal::CanFrame spoof = co::std_frame(co::kCobRpdo1Base + kRight, 4);
    co::put_le16(spoof, 0, co::kCwEnableOperation);
    co::put_le16(spoof, 2, static_cast<std::uint16_t>(std::int16_t{1500}));
    L.inject_drives.push_back(spoof);
    L.cycle();
  }
  EXPECT_TRUE(L.master.health(0, L.k).applied_mismatch);
  EXPECT_LE(L.k - k0, 8U);  // the lag delays it by the cycles the torque takes to leave the tolerance
}

TEST(Cia402Interop, ExtraTpdoStreamIsDetected) {
  Loop L;
  L.until_ready();
  for (int i = 0; i < 10; ++i) L.cycle();
  int cycles = 0;
  while (!L.any_fault() && cycles < 20) {
    hal::CanFrame spoof = co::std_frame(co::kCobTpdo1Base + kLeft, 8);
    co::put_le16(spoof, 0, co::statusword_of(co::DriveState::kOperationEnabled));
    L.inject.push_back(spoof);
    L.cycle();
    ++cycles;
  }
  EXPECT_EQ(L.master.fault(1).kind, Cia402FaultKind::kExtraTpdo);
  EXPECT_LE(cycles, 5);  // status_latency_cycles + 1 extra frames are tolerated
}

// The CiA 402 walk as a pure function of the statusword and the last controlword (CiA 402-2 Tables 30/31).
TEST(Cia402Walk, StatuswordToControlword) {
  using S = co::DriveState;
  auto sw = [](S s) { return co::statusword_of(s); };
  EXPECT_EQ(cia402_walk(sw(S::kSwitchOnDisabled), 0).controlword, co::kCwShutdown);
  EXPECT_EQ(cia402_walk(sw(S::kReadyToSwitchOn), co::kCwShutdown).controlword, co::kCwSwitchOn);
  EXPECT_EQ(cia402_walk(sw(S::kSwitchedOn), co::kCwSwitchOn).controlword, co::kCwEnableOperation);
  EXPECT_FALSE(cia402_walk(sw(S::kSwitchedOn), co::kCwSwitchOn).enabled);
  EXPECT_TRUE(cia402_walk(sw(S::kOperationEnabled), co::kCwEnableOperation).enabled);
  EXPECT_FALSE(cia402_walk(sw(S::kOperationEnabled), co::kCwSwitchOn).enabled);  // a stale status
  const Cia402WalkStep reset = cia402_walk(sw(S::kFault), co::kCwShutdown);
  EXPECT_EQ(reset.controlword, co::kCwFaultReset);
  EXPECT_TRUE(reset.fault_reset);
  const Cia402WalkStep low = cia402_walk(sw(S::kFault), co::kCwFaultReset);  // bit 7 low again: next edge
  EXPECT_EQ(low.controlword, co::kCwDisableVoltage);
  EXPECT_FALSE(low.fault_reset);
  EXPECT_EQ(cia402_walk(sw(S::kQuickStopActive), co::kCwEnableOperation).controlword, co::kCwDisableVoltage);
  EXPECT_EQ(cia402_walk(sw(S::kNotReadyToSwitchOn), 0).controlword, co::kCwShutdown);
  EXPECT_TRUE(cia402_explains(co::kCwEnableOperation, sw(S::kOperationEnabled)));
  EXPECT_FALSE(cia402_explains(co::kCwEnableOperation, sw(S::kSwitchedOn)));
  EXPECT_TRUE(cia402_explains(co::kCwSwitchOn, sw(S::kSwitchedOn)));
  EXPECT_FALSE(cia402_explains(co::kCwSwitchOn, sw(S::kOperationEnabled)));
}

// The heartbeat times from the rate (ms, rounded up) and the master's own consumer of the drives.
TEST(Cia402Interop, HeartbeatTimesFromTheRate) {
  EXPECT_EQ(heartbeat_times(params_at(50)).producer_ms, 100);
  EXPECT_EQ(heartbeat_times(params_at(50)).consumer_ms, 60);
  EXPECT_EQ(heartbeat_times(params_at(500)).producer_ms, 10);
  EXPECT_EQ(heartbeat_times(params_at(500)).consumer_ms, 6);
  EXPECT_EQ(heartbeat_times(params_at(20)).consumer_ms, 150);
  EXPECT_EQ(heartbeat_times(params_at(80)).producer_ms, 63);  // 62.5 ms rounded up
  EXPECT_EQ(heartbeat_times(params_at(80)).consumer_ms, 38);  // 37.5 ms rounded up
  // A firmware heartbeat slower than a third of the consumer time is refused.
  Cia402Params slow = params_at(50);
  slow.master_heartbeat_period_s = 0.1;
  EXPECT_NE(Cia402Profile::check(slow), nullptr);
  EXPECT_EQ(Cia402Profile::check(params_at(50)), nullptr);
  EXPECT_DOUBLE_EQ(heartbeat_times(params_at(50)).master_timeout_s, 0.35);
}

// The SDO client alone: a response is matched to its request (object, command specifier, length); an upload
// is masked to the size it indicates and checked when asked; an abort carries its code.
TEST(Cia402SdoClient, ResponsesAgainstTheirRequest) {
  const Cia402Configuration cfg = cia402_configuration(Cia402ConfigValues{240, 4, 150, 100, 2000, 1}, kRight);
  const Cia402SdoStep& write_1019 = cfg[0];
  const Cia402SdoStep& read_1019 = cfg[1];
  EXPECT_EQ(write_1019.index, co::kObjSyncCounterOverflow);
  EXPECT_TRUE(read_1019.upload && read_1019.check);
  EXPECT_EQ(cfg[4].index, 0x1401);
  EXPECT_EQ(cfg[4].value, co::kPdoCobIdInvalid | 0x305U);
  EXPECT_EQ(cfg.back().index, co::kObjAbortConnection);
  auto rsp = [](std::uint8_t cs, std::uint16_t index, std::uint8_t sub, std::uint32_t v) {
    hal::CanFrame f = co::std_frame(co::kCobSdoTxBase + kRight, 8);
    f.data[0] = cs;
    f.data[1] = static_cast<std::uint8_t>(index & 0xFFU);
    f.data[2] = static_cast<std::uint8_t>(index >> 8U);
    f.data[3] = sub;
    co::put_le32(f, 4, v);
    return f;
  };
  EXPECT_EQ(cia402_sdo_response(write_1019, rsp(0x60, 0x1019, 0, 0)).outcome, Cia402SdoOutcome::kDone);
  EXPECT_EQ(cia402_sdo_response(write_1019, rsp(0x60, 0x1017, 0, 0)).outcome, Cia402SdoOutcome::kRejected);
  EXPECT_EQ(cia402_sdo_response(write_1019, rsp(0x4F, 0x1019, 0, 0)).outcome, Cia402SdoOutcome::kRejected);
  const Cia402SdoResponse ab = cia402_sdo_response(write_1019, rsp(0x80, 0x1019, 0, co::kAbortDeviceState));
  EXPECT_EQ(ab.outcome, Cia402SdoOutcome::kAborted);
  EXPECT_EQ(ab.value, co::kAbortDeviceState);
  // A one-byte upload (0x4F) with garbage in the unused bytes: masked, then checked.
  EXPECT_EQ(cia402_sdo_response(read_1019, rsp(0x4F, 0x1019, 0, 0xABCDEFF0U)).outcome, Cia402SdoOutcome::kDone);
  const Cia402SdoResponse mm = cia402_sdo_response(read_1019, rsp(0x4F, 0x1019, 0, 0xABCDEF00U));
  EXPECT_EQ(mm.outcome, Cia402SdoOutcome::kMismatch);
  EXPECT_EQ(mm.value, 0U);
  hal::CanFrame shortf = rsp(0x60, 0x1019, 0, 0);
  shortf.dlc = 4;
  EXPECT_EQ(cia402_sdo_response(write_1019, shortf).outcome, Cia402SdoOutcome::kRejected);
}

}  // namespace
}  // namespace wmr::drivers
