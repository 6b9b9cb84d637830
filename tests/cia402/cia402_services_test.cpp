// The CiA 301 services of the cia402 profile as their own units (label cia402): the NMT master
// (cia402_nmt_master.hpp), the heartbeat times, producer cadence and consumer (cia402_heartbeat.hpp), the
// EMCY consumer (cia402_emcy.hpp). Frame layouts from CiA 301: NMT 0x000 [command specifier, node] with
// start 0x01, stop 0x02, reset communication 0x82 (7.2.8.3.1); heartbeat 0x700 + node, one byte, boot-up 0x00,
// stopped 0x04, operational 0x05, pre-operational 0x7F (7.2.8.3.2); EMCY 0x080 + node, 8 bytes, error code
// u16 little-endian then the error register 0x1001 (7.2.7.3), error classes of Table 21.
#include <gtest/gtest.h>

#include "firmware/drivers/cia402_emcy.hpp"
#include "firmware/drivers/cia402_heartbeat.hpp"
#include "firmware/drivers/cia402_nmt_master.hpp"
#include "hal/protocol/canopen.hpp"

namespace wmr::drivers {
namespace {

hal::CanFrame frame(std::uint32_t id, std::uint8_t dlc) {
  hal::CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}

TEST(Cia402Nmt, CommandFrames) {
  const hal::CanFrame reset = cia402_nmt_frame(Cia402NmtCommand::kResetCommunication, 5);
  EXPECT_EQ(reset.id, 0x000U);
  EXPECT_FALSE(reset.extended);
  ASSERT_EQ(reset.dlc, 2);
  EXPECT_EQ(reset.data[0], 0x82);
  EXPECT_EQ(reset.data[1], 5);
  EXPECT_EQ(cia402_nmt_frame(Cia402NmtCommand::kStart, 6).data[0], 0x01);
  EXPECT_EQ(cia402_nmt_frame(Cia402NmtCommand::kStart, 6).data[1], 6);
  EXPECT_EQ(cia402_nmt_frame(Cia402NmtCommand::kStop, 127).data[0], 0x02);
  EXPECT_EQ(cia402_nmt_frame(Cia402NmtCommand::kStop, 127).data[1], 127);
}

TEST(Cia402Nmt, SlaveStateJudgedOnlyAfterTheStartWasAnswered) {
  Cia402NmtSlaveView v;
  v.on_heartbeat(0x7F, false);  // pre-operational before the start: no fault
  v.on_heartbeat(0x00, false);  // a boot-up before the start (the answer to reset communication)
  EXPECT_FALSE(v.left_operational());
  v.start_sent();
  v.on_heartbeat(0x7F, false);  // a pre-operational heartbeat sent before the drive took the start
  EXPECT_FALSE(v.left_operational());
  v.on_heartbeat(0x05, true);
  EXPECT_FALSE(v.left_operational());
  EXPECT_EQ(v.state(), 0x05);
  v.on_heartbeat(0x04, true);  // stopped (a third node's NMT stop)
  EXPECT_TRUE(v.left_operational());
  EXPECT_EQ(v.state(), 0x04);
  // A boot-up after the start is a fault even before the drive answered the start.
  Cia402NmtSlaveView b;
  b.start_sent();
  b.on_heartbeat(0x00, false);
  EXPECT_TRUE(b.booted_after_start());
  EXPECT_TRUE(b.left_operational());
  // The start again: the state is judged afresh.
  Cia402NmtSlaveView r;
  r.start_sent();
  r.on_heartbeat(0x7F, true);
  EXPECT_TRUE(r.left_operational());
  r.start_sent();
  EXPECT_FALSE(r.left_operational());
}

TEST(Cia402Heartbeat, TimesFromTheRate) {
  // 3 periods consumer, 5 periods producer, ms rounded up, at least 1 ms.
  EXPECT_EQ(cia402_heartbeat_times(0.02).consumer_ms, 60);
  EXPECT_EQ(cia402_heartbeat_times(0.02).producer_ms, 100);
  EXPECT_EQ(cia402_heartbeat_times(0.002).consumer_ms, 6);
  EXPECT_EQ(cia402_heartbeat_times(0.002).producer_ms, 10);
  EXPECT_EQ(cia402_heartbeat_times(1.0 / 80.0).consumer_ms, 38);
  EXPECT_EQ(cia402_heartbeat_times(1e-4).consumer_ms, 1);
  EXPECT_EQ(cia402_heartbeat_times(100.0).producer_ms, 0xFFFF);  // 16-bit ms
  EXPECT_DOUBLE_EQ(cia402_heartbeat_times(0.02).master_timeout_s, 0.35);
  // The firmware's heartbeat every cycle fits; every 5th cycle does not (one lost heartbeat would trip).
  EXPECT_TRUE(cia402_master_heartbeat_fits(0.02 * static_cast<double>(kCia402MasterHeartbeatEveryCycles),
                                           cia402_heartbeat_times(0.02)));
  EXPECT_FALSE(cia402_master_heartbeat_fits(0.1, cia402_heartbeat_times(0.02)));
  EXPECT_FALSE(cia402_master_heartbeat_fits(0.0, cia402_heartbeat_times(0.02)));
}

TEST(Cia402Heartbeat, DecodeAndConsumer) {
  std::uint8_t s = 0xFF;
  hal::CanFrame hb = frame(0x705, 1);
  hb.data[0] = 0x05;
  ASSERT_TRUE(cia402_heartbeat_decode(hb, s));
  EXPECT_EQ(s, 0x05);
  EXPECT_FALSE(cia402_heartbeat_decode(frame(0x705, 2), s));  // not 1 byte
  hal::CanFrame rtr = frame(0x705, 1);
  rtr.rtr = true;  // node guarding request, not a heartbeat
  EXPECT_FALSE(cia402_heartbeat_decode(rtr, s));

  Cia402HeartbeatConsumer c;
  EXPECT_FALSE(c.lost(10, 10, 17));  // armed at 10, none yet
  EXPECT_FALSE(c.lost(27, 10, 17));
  EXPECT_TRUE(c.lost(28, 10, 17));  // none for more than the limit since armed
  c.on_heartbeat(30);
  EXPECT_FALSE(c.lost(47, 10, 17));
  EXPECT_TRUE(c.lost(48, 10, 17));  // the last one older than the limit
  c.on_heartbeat(45);
  EXPECT_FALSE(c.lost(48, 10, 17));
}

TEST(Cia402Emcy, DecodeAndFaultBits) {
  hal::CanFrame e = frame(0x085, 8);
  e.data[0] = 0x30;  // 0x2130 little-endian: short circuit (current)
  e.data[1] = 0x21;
  e.data[2] = 0x03;  // error register: generic + current
  const Cia402Emcy d = cia402_emcy_decode(e);
  ASSERT_TRUE(d.valid);
  EXPECT_EQ(d.code, 0x2130);
  EXPECT_EQ(d.error_register, 0x03);
  EXPECT_TRUE(d.is_error());
  EXPECT_FALSE(cia402_emcy_decode(frame(0x085, 7)).valid);
  const Cia402Emcy reset = cia402_emcy_decode(frame(0x085, 8));  // 0x0000: error reset
  EXPECT_TRUE(reset.valid);
  EXPECT_FALSE(reset.is_error());
  EXPECT_EQ(fault_bits_of_emcy(0x2310), 1U << 0U);  // current
  EXPECT_EQ(fault_bits_of_emcy(0x4210), 1U << 1U);  // temperature
  EXPECT_EQ(fault_bits_of_emcy(0x3220), 1U << 2U);  // voltage
  EXPECT_EQ(fault_bits_of_emcy(0x7305), 1U << 3U);  // additional modules (sensor)
  EXPECT_EQ(fault_bits_of_emcy(0x8130), 1U << 4U);  // communication (heartbeat): internal
  EXPECT_EQ(fault_bits_of_emcy(0x5530), 1U << 4U);
}

}  // namespace
}  // namespace wmr::drivers
