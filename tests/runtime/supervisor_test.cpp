// Unit tests of the safety supervisor (firmware/supervisor): every fault path, latching and recovery.
#include "firmware/supervisor/supervisor.hpp"

#include <gtest/gtest.h>

namespace wmr::supervisor {
namespace {

// All inputs fresh and healthy.
SupervisorInputs healthy() {
  SupervisorInputs in;
  in.pose_age_cycles = 0;
  in.status_age_cycles = {0, 0};
  in.heartbeat_age_cycles = {0, 0};
  in.driver_operational = {true, true};
  in.driver_fault_bits = {0, 0};
  return in;
}

// With everything fresh the motors may be driven.
TEST(Supervisor, HealthyInputsAreOk) {
  Supervisor s;
  const SupervisorDecision d = s.update(healthy());
  EXPECT_EQ(d.state, SupervisorState::kRun);
  EXPECT_EQ(d.reason, FaultReason::kNone);
  EXPECT_TRUE(d.drive_enabled);
  EXPECT_EQ(d.active, 0U);
}

// Before any data has arrived the supervisor is in FAULT (never drive blind).
TEST(Supervisor, DefaultInputsAreFault) {
  Supervisor s;
  const SupervisorDecision d = s.update(SupervisorInputs{});
  EXPECT_EQ(d.state, SupervisorState::kInit);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_NE(d.active & reason_bit(FaultReason::kPoseStale), 0U);
  EXPECT_NE(d.active & reason_bit(FaultReason::kDriverStatusStale), 0U);
}

// Pose ages 1 and 2 are tolerated, age 3 (the default limit) is a fault.
TEST(Supervisor, PoseStaleAtThreshold) {
  Supervisor s;
  SupervisorInputs in = healthy();
  for (std::uint32_t age = 0; age < 3; ++age) {
    in.pose_age_cycles = age;
    EXPECT_TRUE(s.update(in).drive_enabled) << "age " << age;
  }
  in.pose_age_cycles = 3;
  const SupervisorDecision d = s.update(in);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_EQ(d.reason, FaultReason::kPoseStale);
}

// A configured limit is honoured.
TEST(Supervisor, ConfigurablePoseLimit) {
  SupervisorConfig c;
  c.pose_stale_cycles = 5;
  Supervisor s(c);
  SupervisorInputs in = healthy();
  in.pose_age_cycles = 4;
  EXPECT_TRUE(s.update(in).drive_enabled);
  in.pose_age_cycles = 5;
  EXPECT_FALSE(s.update(in).drive_enabled);
}

// A stale pose fault clears by itself when fresh data is back.
TEST(Supervisor, PoseFaultClearsWhenFresh) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.pose_age_cycles = 10;
  EXPECT_FALSE(s.update(in).drive_enabled);
  in.pose_age_cycles = 0;
  EXPECT_TRUE(s.update(in).drive_enabled);
  EXPECT_EQ(s.fault_entries(), 0U);  // started in FAULT: never entered from OK
}

// Each driver's status is watched separately.
TEST(Supervisor, DriverStatusStalePerDriver) {
  for (std::size_t drv = 0; drv < 2; ++drv) {
    Supervisor s;
    SupervisorInputs in = healthy();
    in.status_age_cycles[drv] = 3;
    const SupervisorDecision d = s.update(in);
    EXPECT_FALSE(d.drive_enabled) << "driver " << drv;
    EXPECT_EQ(d.reason, FaultReason::kDriverStatusStale);
  }
}

// Heartbeats have their own, longer limit.
TEST(Supervisor, HeartbeatStale) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.heartbeat_age_cycles[1] = 14;
  EXPECT_TRUE(s.update(in).drive_enabled);
  in.heartbeat_age_cycles[1] = 15;
  const SupervisorDecision d = s.update(in);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_EQ(d.reason, FaultReason::kDriverHeartbeatStale);
}

// A driver whose heartbeat says it is not operational may not be driven.
TEST(Supervisor, DriverNotOperational) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.driver_operational[0] = false;
  const SupervisorDecision d = s.update(in);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_EQ(d.reason, FaultReason::kDriverNotOperational);
}

// Any fault bit of either driver stops the motors; clearing the bits resumes.
TEST(Supervisor, DriverFaultBitAndRecovery) {
  Supervisor s;
  SupervisorInputs in = healthy();
  EXPECT_TRUE(s.update(in).drive_enabled);
  in.driver_fault_bits[1] = 0x04;
  const SupervisorDecision d = s.update(in);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_EQ(d.state, SupervisorState::kFault);
  EXPECT_EQ(d.reason, FaultReason::kDriverFault);
  EXPECT_EQ(s.fault_entries(), 1U);
  in.driver_fault_bits[1] = 0;
  EXPECT_TRUE(s.update(in).drive_enabled);
}

// Non-finite values and controller errors are faults for that cycle only.
TEST(Supervisor, NonFiniteAndControllerError) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.non_finite = true;
  EXPECT_EQ(s.update(in).reason, FaultReason::kNonFinite);
  in.non_finite = false;
  in.controller_error = true;
  EXPECT_EQ(s.update(in).reason, FaultReason::kControllerError);
  in.controller_error = false;
  EXPECT_TRUE(s.update(in).drive_enabled);
}

// EStop latches through healthy cycles and clears only on an explicit reset.
TEST(Supervisor, EStopLatchesUntilReset) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.estop_seen = true;
  const SupervisorDecision first = s.update(in);
  EXPECT_EQ(first.reason, FaultReason::kEStop);
  EXPECT_EQ(first.state, SupervisorState::kEStop);
  in.estop_seen = false;
  for (int i = 0; i < 100; ++i) {
    const SupervisorDecision d = s.update(in);
    ASSERT_FALSE(d.drive_enabled) << "cycle " << i;
    ASSERT_EQ(d.reason, FaultReason::kEStop);
    ASSERT_TRUE(d.estop_latched);
  }
  in.reset_seen = true;
  const SupervisorDecision d = s.update(in);
  EXPECT_TRUE(d.drive_enabled);
  EXPECT_FALSE(d.estop_latched);
  EXPECT_EQ(s.estops_seen(), 1U);
  EXPECT_EQ(s.resets_accepted(), 1U);
}

// An EStop and a reset in the same cycle: the EStop wins.
TEST(Supervisor, EStopBeatsSimultaneousReset) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.estop_seen = true;
  in.reset_seen = true;
  EXPECT_FALSE(s.update(in).drive_enabled);
  in.estop_seen = false;
  in.reset_seen = false;
  EXPECT_FALSE(s.update(in).drive_enabled);
}

// A reset without a latched EStop does not mask other faults.
TEST(Supervisor, ResetDoesNotClearOtherFaults) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.pose_age_cycles = 7;
  in.reset_seen = true;
  const SupervisorDecision d = s.update(in);
  EXPECT_FALSE(d.drive_enabled);
  EXPECT_EQ(d.reason, FaultReason::kPoseStale);
  EXPECT_EQ(s.resets_accepted(), 0U);
}

// EStop is reported first when several causes are active, and all causes are in the mask.
TEST(Supervisor, ReasonPriorityAndMask) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.estop_seen = true;
  in.pose_age_cycles = 9;
  in.driver_fault_bits[0] = 1;
  const SupervisorDecision d = s.update(in);
  EXPECT_EQ(d.reason, FaultReason::kEStop);
  EXPECT_NE(d.active & reason_bit(FaultReason::kPoseStale), 0U);
  EXPECT_NE(d.active & reason_bit(FaultReason::kDriverFault), 0U);
  EXPECT_EQ(d.active & reason_bit(FaultReason::kNonFinite), 0U);
}

// Fault bits that came with a stale status are reported as stale status (the status is not believed).
TEST(Supervisor, FaultBitsOfStaleStatusIgnored) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.status_age_cycles[0] = 50;
  in.driver_fault_bits[0] = 0xFF;
  const SupervisorDecision d = s.update(in);
  EXPECT_EQ(d.reason, FaultReason::kDriverStatusStale);
  EXPECT_EQ(d.active & reason_bit(FaultReason::kDriverFault), 0U);
}

}  // namespace
}  // namespace wmr::supervisor

namespace wmr::supervisor {
namespace {

// Bit 7 (command watchdog tripped) is informational: it alone does not stop the motors.
TEST(Supervisor, WatchdogBitIsInformational) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.driver_fault_bits[0] = 0x80;
  EXPECT_TRUE(s.update(in).drive_enabled);
  in.driver_fault_bits[0] = 0x81;
  EXPECT_EQ(s.update(in).reason, FaultReason::kDriverFault);
}

// A pose without a fix, and a bus-off bus, are faults that clear when the cause is gone.
TEST(Supervisor, PoseQualityAndBusOff) {
  Supervisor s;
  SupervisorInputs in = healthy();
  in.pose_no_fix = true;
  EXPECT_EQ(s.update(in).reason, FaultReason::kPoseQuality);
  in.pose_no_fix = false;
  in.bus_off = true;
  EXPECT_EQ(s.update(in).reason, FaultReason::kBusOff);
  in.bus_off = false;
  EXPECT_EQ(s.update(in).state, SupervisorState::kRun);
}

}  // namespace
}  // namespace wmr::supervisor
