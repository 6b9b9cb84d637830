// The emulated CiA 402 drive alone (sim/drivers/): SDO server answers and aborts like a real one, NMT and
// heartbeat, PDO remapping rules, the CiA 402 state machine refuses torque until Operation enabled, EMCY on
// an injected fault, quick stop, heartbeat consumer -> abort connection.
#include "sim/drivers/cia402_drive.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace wmr::sim::drivers {
namespace {

namespace co = hal::canopen;
using Frames = std::vector<hal::CanFrame>;

struct Bench {
  explicit Bench(Cia402DriveOptions o = {}) : drive(o) { drive.power_on(0.0, out); }
  Cia402Drive drive;
  Frames out;
  double t = 0.0;

  hal::CanFrame sdo(const hal::CanFrame& req) {
    out.clear();
    drive.on_frame(req, t, out);
    EXPECT_EQ(out.size(), 1U);
    return out.empty() ? hal::CanFrame{} : out.back();
  }
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, std::uint32_t v, std::uint8_t size) {
    const hal::CanFrame r = sdo(co::sdo_download(drive.options().node_id, index, sub, v, size));
    EXPECT_EQ(r.id, co::kCobSdoTxBase + drive.options().node_id);
    if (r.data[0] == co::kSdoAbort) return co::le32(r, 4);
    EXPECT_EQ(r.data[0], co::kSdoDownloadResponse);
    EXPECT_EQ(co::sdo_index(r), index);
    EXPECT_EQ(co::sdo_subindex(r), sub);
    return 0;
  }
  [[nodiscard]] const hal::CanFrame* find(std::uint32_t id) const {
    for (const hal::CanFrame& f : out) {
      if (f.id == id) return &f;
    }
    return nullptr;
  }
  void frame(const hal::CanFrame& f) {
    out.clear();
    drive.on_frame(f, t, out);
  }
  // A stock drive's default 0x1019 = 0: SYNC without data (sync_counter = true: with a counter byte).
  void sync(bool with_counter = false) {
    out.clear();
    hal::CanFrame f = co::std_frame(co::kCobSync, with_counter ? 1 : 0);
    f.data[0] = 1;
    drive.on_sync(f, t, out);
  }
  void rpdo(std::uint16_t cw, std::int16_t torque) {
    hal::CanFrame f = co::std_frame(co::kCobRpdo1Base + drive.options().node_id, 4);
    co::put_le16(f, 0, cw);
    co::put_le16(f, 2, static_cast<std::uint16_t>(torque));
    frame(f);
  }
  // The configuration the firmware's master writes.
  void configure() {
    const std::uint8_t n = drive.options().node_id;
    ASSERT_EQ(write(co::kObjModesOfOperation, 0, 10, 1), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Comm, 1, co::kPdoCobIdInvalid | (0x200U + n), 4), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Map, 0, 0, 1), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Map, 1, co::map_entry(co::kObjControlword, 0, 16), 4), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Map, 2, co::map_entry(co::kObjTargetTorque, 0, 16), 4), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Map, 0, 2, 1), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Comm, 2, 1, 1), 0U);
    ASSERT_EQ(write(co::kObjRpdo1Comm, 1, 0x200U + n, 4), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Comm, 1, co::kPdoCobIdInvalid | (0x180U + n), 4), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Map, 0, 0, 1), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Map, 1, co::map_entry(co::kObjStatusword, 0, 16), 4), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Map, 2, co::map_entry(co::kObjTorqueActual, 0, 16), 4), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Map, 3, co::map_entry(co::kObjPositionActual, 0, 32), 4), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Map, 0, 3, 1), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Comm, 2, 1, 1), 0U);
    ASSERT_EQ(write(co::kObjTpdo1Comm, 1, 0x180U + n, 4), 0U);
    ASSERT_EQ(write(co::kObjProducerHeartbeat, 0, 100, 2), 0U);
    frame(co::nmt(co::NmtCommand::kStart, n));
    ASSERT_EQ(drive.nmt_state(), co::NmtState::kOperational);
  }
};

// Power on: boot-up frame 0x700+n with 0x00, then pre-operational; mandatory objects readable.
TEST(Cia402Drive, BootsAndAnswersUploads) {
  Bench b;
  ASSERT_EQ(b.out.size(), 1U);
  EXPECT_EQ(b.out[0].id, 0x701U);
  EXPECT_EQ(b.out[0].dlc, 1);
  EXPECT_EQ(b.out[0].data[0], 0x00);
  EXPECT_EQ(b.drive.nmt_state(), co::NmtState::kPreOperational);
  hal::CanFrame r = b.sdo(co::sdo_upload(1, co::kObjDeviceType, 0));
  EXPECT_EQ(r.data[0], 0x43);  // 4 bytes
  EXPECT_EQ(co::le32(r, 4), co::kDeviceType402);
  r = b.sdo(co::sdo_upload(1, co::kObjErrorRegister, 0));
  EXPECT_EQ(r.data[0], 0x4F);  // 1 byte
  r = b.sdo(co::sdo_upload(1, co::kObjIdentity, 0));
  EXPECT_EQ(r.data[4], 4);
  r = b.sdo(co::sdo_upload(1, co::kObjStatusword, 0));
  EXPECT_EQ(r.data[0], 0x4B);  // 2 bytes
  EXPECT_EQ(co::decode_statusword(co::le16(r, 4)), co::DriveState::kSwitchOnDisabled);
}

// The abort codes of CiA 301 Table 22 for the usual mistakes.
TEST(Cia402Drive, SdoAbortsLikeARealServer) {
  Bench b;
  EXPECT_EQ(b.write(0x2000, 0, 1, 4), co::kAbortNoObject);
  EXPECT_EQ(b.write(co::kObjIdentity, 9, 1, 4), co::kAbortNoSubindex);
  EXPECT_EQ(b.write(co::kObjModesOfOperation, 0, 8, 1), co::kAbortValueRange);  // only mode 10
  EXPECT_EQ(b.write(co::kObjStatusword, 0, 1, 2), co::kAbortReadOnly);
  EXPECT_EQ(b.write(co::kObjDeviceType, 0, 1, 4), co::kAbortReadOnly);
  EXPECT_EQ(b.write(co::kObjProducerHeartbeat, 0, 100, 4), co::kAbortLength);
  // Mapping while the PDO is enabled (COB-id bit 31 clear): wrong device state.
  EXPECT_EQ(b.write(co::kObjRpdo1Map, 0, 0, 1), co::kAbortDeviceState);
  // Disabled, but entries only with sub 0 = 0.
  EXPECT_EQ(b.write(co::kObjRpdo1Comm, 1, co::kPdoCobIdInvalid | 0x201U, 4), 0U);
  EXPECT_EQ(b.write(co::kObjRpdo1Map, 1, co::map_entry(co::kObjTargetTorque, 0, 16), 4), co::kAbortDeviceState);
  EXPECT_EQ(b.write(co::kObjRpdo1Map, 0, 0, 1), 0U);
  EXPECT_EQ(b.write(co::kObjRpdo1Map, 1, co::map_entry(co::kObjStatusword, 0, 16), 4),
            co::kAbortCannotMap);  // ro into RPDO
  EXPECT_EQ(b.write(co::kObjRpdo1Map, 1, co::map_entry(co::kObjTargetTorque, 0, 32), 4),
            co::kAbortCannotMap);  // wrong length
  EXPECT_EQ(b.write(co::kObjRpdo1Map, 1, co::map_entry(0x2222, 0, 16), 4), co::kAbortNoObject);
  // Changing the COB-id of a valid PDO is refused.
  EXPECT_EQ(b.write(co::kObjTpdo1Comm, 1, 0x190U, 4), co::kAbortValueRange);
  EXPECT_EQ(b.write(co::kObjTpdo1Comm, 2, 250, 1), co::kAbortValueRange);  // reserved transmission type
  hal::CanFrame r = b.sdo(co::sdo_upload(1, 0x2000, 0));
  EXPECT_EQ(r.data[0], co::kSdoAbort);
  EXPECT_EQ(co::le32(r, 4), co::kAbortNoObject);
}

// Torque only in Operation enabled; the controlword walk 0x06 -> 0x07 -> 0x0F; TPDO1 as mapped.
TEST(Cia402Drive, RefusesTorqueUntilOperationEnabled) {
  Bench b;
  b.configure();
  b.rpdo(co::kCwShutdown, 500);
  EXPECT_EQ(b.drive.state(), co::DriveState::kReadyToSwitchOn);
  EXPECT_EQ(b.drive.motor_torque_Nm(), 0.0);
  EXPECT_GT(b.drive.counters().torque_refused, 0U);
  b.rpdo(co::kCwSwitchOn, 500);
  EXPECT_EQ(b.drive.state(), co::DriveState::kSwitchedOn);
  EXPECT_EQ(b.drive.motor_torque_Nm(), 0.0);
  b.rpdo(co::kCwEnableOperation, 500);
  EXPECT_EQ(b.drive.state(), co::DriveState::kOperationEnabled);
  EXPECT_DOUBLE_EQ(b.drive.motor_torque_Nm(), 0.25);  // 500 per mille of 500 mN m
  b.rpdo(co::kCwEnableOperation, 30000);              // clamped to 0x6072 = 2000 per mille
  EXPECT_DOUBLE_EQ(b.drive.motor_torque_Nm(), 1.0);
  b.drive.set_wheel_angle(2.0 * 3.141592653589793);  // one wheel turn = 48 motor turns
  b.sync();
  const hal::CanFrame* t1 = b.find(0x181U);
  ASSERT_NE(t1, nullptr);
  const hal::CanFrame& tpdo = *t1;
  ASSERT_EQ(tpdo.dlc, 8);
  EXPECT_EQ(co::decode_statusword(co::le16(tpdo, 0)), co::DriveState::kOperationEnabled);
  EXPECT_EQ(static_cast<std::int16_t>(co::le16(tpdo, 2)), 2000);
  EXPECT_EQ(static_cast<std::int32_t>(co::le32(tpdo, 4)), 48 * 4096);
  b.rpdo(co::kCwSwitchOn, 500);  // disable operation
  EXPECT_EQ(b.drive.state(), co::DriveState::kSwitchedOn);
  EXPECT_EQ(b.drive.motor_torque_Nm(), 0.0);
}

// No PDO outside NMT operational; NMT stop silences SDO too; reset communication boots again.
TEST(Cia402Drive, NmtStatesGatePdoAndSdo) {
  Bench b;
  b.rpdo(co::kCwShutdown, 0);
  EXPECT_EQ(b.drive.state(), co::DriveState::kSwitchOnDisabled);  // pre-operational: RPDO ignored
  b.sync();
  EXPECT_TRUE(b.out.empty());  // no TPDO either
  b.frame(co::nmt(co::NmtCommand::kStop, 1));
  EXPECT_EQ(b.drive.nmt_state(), co::NmtState::kStopped);
  b.frame(co::sdo_upload(1, co::kObjDeviceType, 0));
  EXPECT_TRUE(b.out.empty());
  b.frame(co::nmt(co::NmtCommand::kStart, 2));  // another node
  EXPECT_EQ(b.drive.nmt_state(), co::NmtState::kStopped);
  b.frame(co::nmt(co::NmtCommand::kResetCommunication, 0));  // all nodes
  ASSERT_EQ(b.out.size(), 1U);
  EXPECT_EQ(b.out[0].id, 0x701U);
  EXPECT_EQ(b.out[0].data[0], 0x00);
  EXPECT_EQ(b.drive.nmt_state(), co::NmtState::kPreOperational);
}

// Heartbeat producer every 0x1017 ms on the emulator's clock; silent after heartbeat_stop_s.
TEST(Cia402Drive, HeartbeatProducer) {
  Cia402DriveOptions o;
  o.heartbeat_stop_s = 0.5;
  Bench b(o);
  ASSERT_EQ(b.write(co::kObjProducerHeartbeat, 0, 100, 2), 0U);
  int beats = 0;
  for (int k = 0; k < 50; ++k) {  // 1 s at 20 ms
    b.t = 0.02 * k;
    b.out.clear();
    b.drive.tick(b.t, b.out);
    for (const hal::CanFrame& f : b.out) {
      if (f.id == 0x701U) {
        EXPECT_EQ(f.data[0], 0x7F);  // pre-operational
        EXPECT_LT(b.t, 0.5);
        ++beats;
      }
    }
  }
  EXPECT_EQ(beats, 5);  // 0, 0.1, 0.2, 0.3, 0.4 s
}

// An injected fault: EMCY 0x80+n with the code and the error register, Fault state, torque 0; the fault
// reset (rising edge of bit 7) -> EMCY 0x0000 and Switch on disabled.
TEST(Cia402Drive, InjectedFaultSendsEmcyAndResets) {
  Cia402DriveOptions o;
  o.fault_at_s = 1.0;
  o.fault_code = 0x2310;
  Bench b(o);
  b.configure();
  b.rpdo(co::kCwShutdown, 0);
  b.rpdo(co::kCwEnableOperation, 100);
  ASSERT_GT(b.drive.motor_torque_Nm(), 0.0);
  b.t = 1.0;
  b.sync();
  bool emcy = false;
  for (const hal::CanFrame& f : b.out) {
    if (f.id == 0x081U) {
      emcy = true;
      EXPECT_EQ(co::le16(f, 0), 0x2310);
      EXPECT_EQ(f.data[2], 0x03);  // generic + current
    }
  }
  EXPECT_TRUE(emcy);
  EXPECT_EQ(b.drive.state(), co::DriveState::kFault);
  EXPECT_EQ(b.drive.motor_torque_Nm(), 0.0);
  b.rpdo(co::kCwEnableOperation, 100);
  EXPECT_EQ(b.drive.state(), co::DriveState::kFault);  // no command leaves Fault but the reset
  b.rpdo(co::kCwFaultReset, 0);
  EXPECT_EQ(b.drive.state(), co::DriveState::kSwitchOnDisabled);
  ASSERT_EQ(b.out.size(), 1U);
  EXPECT_EQ(b.out[0].id, 0x081U);
  EXPECT_EQ(co::le16(b.out[0], 0), 0x0000);
}

// Quick stop: Operation enabled -> Quick stop active (torque 0) -> Switch on disabled after the ramp (605A = 2).
TEST(Cia402Drive, QuickStop) {
  Bench b;
  b.configure();
  b.rpdo(co::kCwShutdown, 0);
  b.rpdo(co::kCwEnableOperation, 100);
  b.rpdo(co::kCwQuickStop, 100);
  EXPECT_EQ(b.drive.state(), co::DriveState::kQuickStopActive);
  EXPECT_EQ(b.drive.motor_torque_Nm(), 0.0);
  b.sync();
  EXPECT_EQ(b.drive.state(), co::DriveState::kQuickStopActive);
  b.t = 0.2;
  b.sync();
  EXPECT_EQ(b.drive.state(), co::DriveState::kSwitchOnDisabled);
}

// The heartbeat consumer (0x1016) of the master: lost -> 0x6007 = 1 -> Fault with EMCY 0x8130.
TEST(Cia402Drive, MasterHeartbeatLossFaultsTheDrive) {
  Bench b;
  b.configure();
  ASSERT_EQ(b.write(co::kObjConsumerHeartbeat, 1, (4U << 16U) | 300U, 4), 0U);
  b.rpdo(co::kCwShutdown, 0);
  b.rpdo(co::kCwEnableOperation, 100);
  hal::CanFrame hb = co::std_frame(0x704, 1);
  hb.data[0] = 0x05;
  b.frame(hb);
  b.t = 0.3;
  b.sync();
  EXPECT_EQ(b.drive.state(), co::DriveState::kOperationEnabled);
  b.t = 0.32;
  b.sync();
  EXPECT_EQ(b.drive.state(), co::DriveState::kFault);
  bool emcy = false;
  for (const hal::CanFrame& f : b.out) emcy = emcy || (f.id == 0x081U && co::le16(f, 0) == 0x8130);
  EXPECT_TRUE(emcy);
}

// Options: never boots (silent), fault at start-up, injected SDO abort.
TEST(Cia402Drive, FaultOptions) {
  Cia402DriveOptions silent;
  silent.never_boot = true;
  Cia402Drive d(silent);
  Frames out;
  d.power_on(0.0, out);
  d.on_frame(co::sdo_upload(1, co::kObjDeviceType, 0), 0.0, out);
  d.on_sync(co::std_frame(co::kCobSync, 0), 0.0, out);
  EXPECT_TRUE(out.empty());

  Cia402DriveOptions f;
  f.fault_at_start = true;
  Bench b(f);
  EXPECT_EQ(b.drive.state(), co::DriveState::kFault);
  ASSERT_EQ(b.out.size(), 2U);  // boot-up, EMCY
  EXPECT_EQ(b.out[1].id, 0x081U);
  EXPECT_EQ(co::le16(b.out[1], 0), 0x5530);

  Cia402DriveOptions a;
  a.sdo_abort = SdoAbortInjection{true, co::kObjTpdo1Map, 3, co::kAbortPdoLength};
  Bench c(a);
  EXPECT_EQ(c.write(co::kObjTpdo1Comm, 1, co::kPdoCobIdInvalid | 0x181U, 4), 0U);
  EXPECT_EQ(c.write(co::kObjTpdo1Map, 0, 0, 1), 0U);
  EXPECT_EQ(c.write(co::kObjTpdo1Map, 3, co::map_entry(co::kObjPositionActual, 0, 32), 4), co::kAbortPdoLength);
  EXPECT_EQ(c.write(co::kObjTpdo1Map, 3, co::map_entry(co::kObjPositionActual, 0, 32), 4), 0U);  // once
}

}  // namespace
}  // namespace wmr::sim::drivers

// The plant's torque-input path (the torque-source actuator): from rest (no back-EMF yet) one Euler step
// under tau = ka1 u equals the voltage path under u bit for bit; later the voltage path is slowed by its
// back-EMF term Ka2 X1 v and the torque path is not.
#include "sim/plant.hpp"
namespace wmr::sim {
namespace {
TEST(Cia402Plant, TorqueInputMatchesVoltageAtRestAndHasNoBackEmf) {
  PlantOptions o;
  o.integrator = Integrator::kEuler;
  o.step_s = 0.02;
  o.model.disturbance = false;
  o.model.friction = false;
  const PlantParams p;
  Plant volt(p, o, Vec3::Zero());
  Plant torque(p, o, Vec3::Zero());
  const Vec2 u{6.0, 6.0};
  (void)volt.advance(0.02, u);
  torque.advance_torque(0.02, p.ka1_Nm_per_V * u);
  EXPECT_EQ(volt.state().v(0), torque.state().v(0));
  EXPECT_EQ(volt.state().v(1), torque.state().v(1));
  EXPECT_DOUBLE_EQ(torque.applied_voltage_V()(0), 6.0);  // the voltage equivalent tau / ka1
  for (int i = 0; i < 100; ++i) {
    (void)volt.advance(0.02, u);
    torque.advance_torque(0.02, p.ka1_Nm_per_V * u);
  }
  EXPECT_GT(torque.state().v(0), volt.state().v(0) * 1.5);
  torque.advance_torque(0.02, Vec2{std::nan(""), 0.0});  // non-finite -> 0 N m
  EXPECT_TRUE(torque.state().v.allFinite());
}
}  // namespace
}  // namespace wmr::sim

// The drive's supply limit: with bus_limit_V the realised torque is the target while |u| = |tau + ka2 w| / ka1
// stays within the supply, and the top speed is the voltage plant's at that voltage (no runaway).
namespace wmr::sim {
namespace {
TEST(Cia402Plant, SupplyLimitBoundsTheSpeedButNotTheTorqueBelowIt) {
  const PlantParams p;
  const Vec2 v_slow{0.1, 0.0};
  const Vec2 tau{10.0, 10.0};
  EXPECT_EQ(realised_torque(p, tau, v_slow, 24.0), tau);  // headroom: exactly the target
  PlantOptions o;
  o.model.disturbance = false;
  Plant limited(p, o, Vec3::Zero());
  Plant ideal(p, o, Vec3::Zero());
  for (int i = 0; i < 500; ++i) {  // 10 s at the maximum torque
    limited.advance_torque(0.02, Vec2{48.0, 48.0}, 24.0);
    ideal.advance_torque(0.02, Vec2{48.0, 48.0});
  }
  // No-load wheel speed at 24 V: ka1 U / ka2 = 25 rad/s, r = 0.1 m: 2.5 m/s (friction lowers it a little).
  EXPECT_LT(limited.state().v(0), 2.5);
  EXPECT_GT(limited.state().v(0), 2.0);
  EXPECT_GT(ideal.state().v(0), 20.0);
}
}  // namespace
}  // namespace wmr::sim
