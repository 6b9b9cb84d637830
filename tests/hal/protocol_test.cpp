// Tests of the wire protocol codec (hal/protocol): golden frames, round trips, every rejection path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "hal/protocol/e2e.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace p = wmr::hal::protocol;
using wmr::hal::CanFrame;

namespace {

CanFrame frame(std::uint32_t id, std::vector<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) f.data[i] = bytes[i];
  return f;
}

// A frame of a protected message with its E2E CRC appended (the bytes given are all but the last).
CanFrame sealed(std::uint32_t id, std::vector<std::uint8_t> bytes) {
  bytes.push_back(0);
  CanFrame f = frame(id, bytes);
  f.data[f.dlc - 1] = p::e2e::frame_crc(id, f.data.data(), f.dlc);
  return f;
}

template <typename Msg>
CanFrame encoded(const Msg& m) {
  CanFrame f;
  EXPECT_EQ(p::encode(m, f), p::CodecStatus::kOk);
  return f;
}

void expect_frame(const CanFrame& got, const CanFrame& want) {
  EXPECT_EQ(got.id, want.id);
  EXPECT_EQ(got.dlc, want.dlc);
  EXPECT_FALSE(got.extended);
  EXPECT_FALSE(got.rtr);
  EXPECT_FALSE(got.error);
  for (std::size_t i = 0; i < CanFrame::kMaxDlc; ++i) EXPECT_EQ(got.data[i], want.data[i]) << "byte " << i;
}

}  // namespace

// The golden table: hand-computed little-endian payloads for one sample of every message kind.
TEST(ProtocolGolden, EveryMessageEncodesToTheHandComputedBytes) {
  // The E2E CRC bytes (last byte of EStop, EStopReset, MotorCommand, PoseXY, PoseHeading) were computed
  // independently (CRC-8 SAE J1850, 0x1D, init/xorout 0xFF, over id low, id high, payload).
  expect_frame(encoded(p::EStop{p::EStopReason::kOperator}), frame(0x001, {0x01, 0x00, 0x88}));
  expect_frame(encoded(p::EStopReset{}), frame(0x002, {0xA5, 0x00, 0x00, 0x00, 0x00, 0x00, 0x9C}));
  expect_frame(encoded(p::EStopReset{3, 0x12345678U}), frame(0x002, {0xA5, 0x03, 0x78, 0x56, 0x34, 0x12, 0x23}));
  expect_frame(encoded(p::ResetChallenge{0x12345678U, 9}), frame(0x383, {0x78, 0x56, 0x34, 0x12, 0x09}));
  expect_frame(encoded(p::Sync{7}), frame(0x080, {0x07}));
  expect_frame(encoded(p::MotorCommand{p::Motor::kRight, 12.345, 0x42, p::MotorMode::kVoltage}),
               frame(0x201, {0x39, 0x30, 0x42, 0x01, 0x4D}));
  expect_frame(encoded(p::MotorCommand{p::Motor::kLeft, -1.5, 255, p::MotorMode::kOff}),
               frame(0x202, {0x24, 0xFA, 0xFF, 0x00, 0x6C}));
  expect_frame(encoded(p::MotorStatus{p::Motor::kLeft, -2, -24.0, 0x81, 9}),
               frame(0x182, {0xFE, 0xFF, 0xFF, 0xFF, 0x40, 0xA2, 0x81, 0x09}));
  expect_frame(encoded(p::Heartbeat{p::NodeId::kFirmware, p::NodeState::kOperational}), frame(0x704, {0x05}));
  expect_frame(encoded(p::PoseXY{1.0, -0.0001, 3}), frame(0x300, {0x10, 0x27, 0x00, 0xFF, 0xFF, 0xFF, 0x03, 0x0D}));
  expect_frame(encoded(p::PoseHeading{-3.141593, 200, 100}), frame(0x301, {0x27, 0x10, 0xD0, 0xFF, 0xC8, 0x64, 0x4B}));
  expect_frame(encoded(p::ControllerStatus{p::SupervisorStateWire::kFault, p::FaultReasonWire::kPoseStale, 17, 300,
                                           0.001234, 0.0005}),
               frame(0x380, {0x02, 0x01, 0x11, 0x2C, 0x01, 0xD2, 0x04, 0x05}));
  expect_frame(encoded(p::ControllerErrors{0.123, -0.001, 0.5, 4, 3}),
               frame(0x381, {0x7B, 0x00, 0xFF, 0xFF, 0x88, 0x13, 0x04, 0x03}));
}

// The golden bytes decode back to the sample values (the decoder reads what the encoder wrote).
TEST(ProtocolGolden, GoldenBytesDecodeToTheSampleValues) {
  p::DecodeCounters c;
  p::MotorStatus ms;
  ASSERT_EQ(p::decode(frame(0x182, {0xFE, 0xFF, 0xFF, 0xFF, 0x40, 0xA2, 0x81, 0x09}), ms, c), p::CodecStatus::kOk);
  EXPECT_EQ(ms.motor, p::Motor::kLeft);
  EXPECT_EQ(ms.encoder_ticks, -2);
  EXPECT_EQ(ms.applied_voltage_V, -24.0);
  EXPECT_EQ(ms.fault_bits, 0x81);
  EXPECT_EQ(ms.counter, 9);
  p::PoseXY xy;
  ASSERT_EQ(p::decode(frame(0x300, {0x10, 0x27, 0x00, 0xFF, 0xFF, 0xFF, 0x03, 0x0D}), xy, c), p::CodecStatus::kOk);
  EXPECT_EQ(xy.x_m, 1.0);
  EXPECT_EQ(xy.y_m, -1.0 / 10000.0);
  EXPECT_EQ(xy.counter, 3);
  p::PoseHeading ph;
  ASSERT_EQ(p::decode(frame(0x301, {0x27, 0x10, 0xD0, 0xFF, 0xC8, 0x64, 0x4B}), ph, c), p::CodecStatus::kOk);
  EXPECT_EQ(ph.phi_rad, -3141593.0 / 1e6);
  EXPECT_EQ(ph.counter, 200);
  EXPECT_EQ(ph.quality_pct, 100);
  p::MotorCommand mc;
  ASSERT_EQ(p::decode(frame(0x201, {0x39, 0x30, 0x42, 0x01, 0x4D}), mc, c), p::CodecStatus::kOk);
  EXPECT_EQ(mc.motor, p::Motor::kRight);
  EXPECT_EQ(mc.voltage_V, 12345.0 / 1000.0);
  EXPECT_EQ(mc.mode, p::MotorMode::kVoltage);
  p::Heartbeat hb;
  ASSERT_EQ(p::decode(frame(0x703, {0x7F}), hb, c), p::CodecStatus::kOk);
  EXPECT_EQ(hb.node, p::NodeId::kLocalisation);
  EXPECT_EQ(hb.state, p::NodeState::kPreOperational);
  EXPECT_EQ(c.ok, 5U);
  EXPECT_EQ(c.rejected(), 0U);
}

// A wrong DLC is rejected and counted, and the output is left untouched.
TEST(ProtocolReject, WrongDlcIsRejectedAndCounted) {
  p::DecodeCounters c;
  p::MotorCommand mc;
  mc.voltage_V = 99.0;
  EXPECT_EQ(p::decode(frame(0x201, {0x39, 0x30, 0x42, 0x01}), mc, c), p::CodecStatus::kWrongDlc);
  EXPECT_EQ(p::decode(frame(0x201, {0x39, 0x30, 0x42, 0x01, 0x4D, 0x00}), mc, c), p::CodecStatus::kWrongDlc);
  EXPECT_EQ(mc.voltage_V, 99.0);
  p::PoseXY xy;
  EXPECT_EQ(p::decode(frame(0x300, {0, 0, 0, 0, 0, 0, 0}), xy, c), p::CodecStatus::kWrongDlc);
  EXPECT_EQ(c.wrong_dlc, 3U);
  EXPECT_EQ(c.ok, 0U);
}

// A frame of another message is rejected as a wrong id by every typed decoder.
TEST(ProtocolReject, WrongIdIsRejectedAndCounted) {
  p::DecodeCounters c;
  p::PoseXY xy;
  p::PoseHeading ph;
  p::MotorCommand mc;
  p::MotorStatus ms;
  p::Heartbeat hb;
  p::EStop es;
  EXPECT_EQ(p::decode(frame(0x301, {0, 0, 0, 0, 0, 0, 0, 0}), xy, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(p::decode(frame(0x300, {0, 0, 0, 0, 0, 0}), ph, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(p::decode(frame(0x203, {0, 0, 0, 0}), mc, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(p::decode(frame(0x183, {0, 0, 0, 0, 0, 0, 0, 0}), ms, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(p::decode(frame(0x705, {5}), hb, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(p::decode(frame(0x700, {5}), hb, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(p::decode(frame(0x002, {0xA5}), es, c), p::CodecStatus::kWrongId);
  EXPECT_EQ(c.wrong_id, 7U);
}

// Extended ids, RTR and error frames never decode as protocol messages.
TEST(ProtocolReject, ExtendedRtrAndErrorFramesAreWrongFormat) {
  p::DecodeCounters c;
  p::EStop es;
  CanFrame f = frame(0x001, {0x01});
  f.extended = true;
  EXPECT_EQ(p::decode(f, es, c), p::CodecStatus::kWrongFormat);
  f.extended = false;
  f.rtr = true;
  EXPECT_EQ(p::decode(f, es, c), p::CodecStatus::kWrongFormat);
  f.rtr = false;
  f.error = true;
  EXPECT_EQ(p::decode(f, es, c), p::CodecStatus::kWrongFormat);
  EXPECT_EQ(c.wrong_format, 3U);
  EXPECT_EQ(p::classify(frame(0x300, {})), p::MessageKind::kPoseXY);
  CanFrame ext = frame(0x300, {});
  ext.extended = true;
  EXPECT_EQ(p::classify(ext), p::MessageKind::kUnknown);
}

// Values outside the DBC ranges are rejected on decode (and counted) for every ranged signal.
TEST(ProtocolReject, OutOfRangeValuesAreRejectedAndCounted) {
  p::DecodeCounters c;
  p::MotorCommand mc;
  EXPECT_EQ(p::decode(sealed(0x201, {0xC1, 0x5D, 0, 1}), mc, c), p::CodecStatus::kOutOfRange);  // 24001 mV
  EXPECT_EQ(p::decode(sealed(0x201, {0x3F, 0xA2, 0, 1}), mc, c), p::CodecStatus::kOutOfRange);  // -24001 mV
  EXPECT_EQ(p::decode(sealed(0x201, {0, 0, 0, 2}), mc, c), p::CodecStatus::kOutOfRange);        // mode 2
  p::MotorStatus ms;
  EXPECT_EQ(p::decode(frame(0x181, {0, 0, 0, 0, 0xC1, 0x5D, 0, 0}), ms, c), p::CodecStatus::kOutOfRange);
  p::PoseHeading ph;
  EXPECT_EQ(p::decode(sealed(0x301, {0, 0, 0, 0, 0, 101}), ph, c), p::CodecStatus::kOutOfRange);
  p::EStop es;
  EXPECT_EQ(p::decode(sealed(0x001, {0x00, 0x00}), es, c), p::CodecStatus::kOutOfRange);  // reason 0 is not a reason
  p::EStopReset er;
  EXPECT_EQ(p::decode(sealed(0x002, {0x00, 0x00, 0, 0, 0, 0}), er, c),
            p::CodecStatus::kOutOfRange);  // a zero byte never resets
  EXPECT_EQ(p::decode(sealed(0x002, {0xA4, 0x00, 0, 0, 0, 0}), er, c), p::CodecStatus::kOutOfRange);
  p::Heartbeat hb;
  EXPECT_EQ(p::decode(frame(0x701, {200}), hb, c), p::CodecStatus::kOutOfRange);
  p::ControllerStatus cs;
  EXPECT_EQ(p::decode(frame(0x380, {4, 0, 0, 0, 0, 0, 0, 0}), cs, c), p::CodecStatus::kOutOfRange);
  p::ControllerErrors ce;
  EXPECT_EQ(p::decode(frame(0x381, {0, 0, 0, 0, 0, 0, 0, 4}), ce, c), p::CodecStatus::kOutOfRange);
  EXPECT_EQ(c.out_of_range, 11U);
  EXPECT_EQ(c.ok, 0U);
  // The boundary values themselves are accepted.
  EXPECT_EQ(p::decode(sealed(0x201, {0xC0, 0x5D, 0, 1}), mc, c), p::CodecStatus::kOk);
  EXPECT_EQ(mc.voltage_V, 24.0);
  EXPECT_EQ(p::decode(sealed(0x002, {0xA5, 0x00, 0, 0, 0, 0}), er, c), p::CodecStatus::kOk);
}

// Encoders refuse NaN/Inf and values beyond the range instead of wrapping or clamping silently.
TEST(ProtocolEncode, NonFiniteAndOutOfRangeAreRefused) {
  CanFrame f;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(p::encode(p::MotorCommand{p::Motor::kRight, nan, 0, p::MotorMode::kVoltage}, f),
            p::CodecStatus::kNotFinite);
  EXPECT_EQ(p::encode(p::PoseXY{inf, 0.0, 0}, f), p::CodecStatus::kNotFinite);
  EXPECT_EQ(p::encode(p::MotorCommand{p::Motor::kRight, 24.001, 0, p::MotorMode::kVoltage}, f),
            p::CodecStatus::kOutOfRange);
  EXPECT_EQ(p::encode(p::MotorCommand{p::Motor::kRight, 1e300, 0, p::MotorMode::kVoltage}, f),
            p::CodecStatus::kOutOfRange);
  EXPECT_EQ(p::encode(p::PoseXY{838.9, 0.0, 0}, f), p::CodecStatus::kOutOfRange);
  EXPECT_EQ(p::encode(p::PoseHeading{0.0, 0, 101}, f), p::CodecStatus::kOutOfRange);
  EXPECT_EQ(p::encode(p::MotorCommand{static_cast<p::Motor>(3), 0.0, 0, p::MotorMode::kOff}, f),
            p::CodecStatus::kWrongId);
  EXPECT_EQ(p::encode(p::Heartbeat{static_cast<p::NodeId>(9), p::NodeState::kOperational}, f),
            p::CodecStatus::kWrongId);
  // Within half an LSB of the limit rounds onto the limit.
  ASSERT_EQ(p::encode(p::MotorCommand{p::Motor::kRight, 24.0004, 0, p::MotorMode::kVoltage}, f), p::CodecStatus::kOk);
  EXPECT_EQ(f.data[0], 0xC0);
  EXPECT_EQ(f.data[1], 0x5D);
}

// saturate() clamps to the DBC range; quantize() is exactly decode(encode(saturate(x))).
TEST(ProtocolQuantize, QuantizeEqualsTheWireRoundTrip) {
  const p::SignalSpec& v = p::spec::kMotorCommand[0];
  EXPECT_EQ(p::saturate(v, 30.0), 24.0);
  EXPECT_EQ(p::saturate(v, -30.0), -24.0);
  EXPECT_EQ(p::quantize(v, 1.23449), 1.234);
  EXPECT_EQ(p::quantize(v, 1.2345), 1.235);  // 1.2345 * 1000 is exactly 1234.5 in double: a tie, away from zero
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> volts(-30.0, 30.0);
  std::uniform_real_distribution<double> metres(-100.0, 100.0);
  p::DecodeCounters c;
  for (int i = 0; i < 10000; ++i) {
    const double u = volts(rng);
    CanFrame f;
    ASSERT_EQ(p::encode(p::MotorCommand{p::Motor::kLeft, p::saturate(v, u), 1, p::MotorMode::kVoltage}, f),
              p::CodecStatus::kOk);
    p::MotorCommand back;
    ASSERT_EQ(p::decode(f, back, c), p::CodecStatus::kOk);
    ASSERT_EQ(back.voltage_V, p::quantize(v, u));
    ASSERT_LE(std::abs(back.voltage_V - p::saturate(v, u)), 0.0005 + 1e-12);
    const double x = metres(rng);
    const double y = metres(rng);
    ASSERT_EQ(p::encode(p::PoseXY{x, y, 0}, f), p::CodecStatus::kOk);
    p::PoseXY xy;
    ASSERT_EQ(p::decode(f, xy, c), p::CodecStatus::kOk);
    ASSERT_EQ(xy.x_m, p::quantize(p::spec::kPoseXY[0], x));
    ASSERT_EQ(xy.y_m, p::quantize(p::spec::kPoseXY[1], y));
    ASSERT_LE(std::abs(xy.x_m - x), 0.00005 + 1e-12);
  }
  EXPECT_TRUE(std::isnan(p::quantize(v, std::numeric_limits<double>::quiet_NaN())));
}

// put_raw/get_raw place signals at arbitrary bit offsets and sign-extend, without touching other bits.
TEST(ProtocolBits, RawAccessIsBitExactAndIsolated) {
  const p::SignalSpec& y = p::spec::kPoseXY[1];  // 24 bits at bit 24: bytes 3..5
  std::array<std::uint8_t, 8> d{};
  d.fill(0xFF);
  p::put_raw(d, y, 0);
  EXPECT_EQ(d[2], 0xFF);
  EXPECT_EQ(d[3], 0x00);
  EXPECT_EQ(d[5], 0x00);
  EXPECT_EQ(d[6], 0xFF);
  EXPECT_EQ(p::get_raw(d, y), 0);
  for (std::int64_t raw : {y.raw_min, y.raw_max, std::int64_t{-1}, std::int64_t{1}, std::int64_t{1234567}}) {
    p::put_raw(d, y, raw);
    EXPECT_EQ(p::get_raw(d, y), raw);
    EXPECT_EQ(p::get_raw(d, p::spec::kPoseXY[2]), 0xFF);  // the counter byte is untouched
  }
}

// The table itself is consistent: ids unique, signals inside the DLC and non-overlapping.
TEST(ProtocolTable, SignalsFitTheirFramesAndDoNotOverlap) {
  for (std::size_t i = 0; i < p::kMessages.size(); ++i) {
    const p::MessageSpec& m = p::kMessages[i];
    EXPECT_EQ(p::find_message(m.id), &m);
    std::uint64_t used = 0;
    for (std::size_t s = 0; s < m.signal_count; ++s) {
      const p::SignalSpec& sig = m.signals[s];
      ASSERT_LE(sig.start_bit + sig.length, m.dlc * 8) << m.name << "." << sig.name;
      const std::uint64_t bits = ((sig.length == 64 ? 0 : (std::uint64_t{1} << sig.length)) - 1) << sig.start_bit;
      EXPECT_EQ(used & bits, 0U) << m.name << "." << sig.name;
      used |= bits;
      EXPECT_LE(sig.raw_min, sig.raw_max);
    }
    for (std::size_t j = i + 1; j < p::kMessages.size(); ++j) EXPECT_NE(m.id, p::kMessages[j].id);
  }
}
