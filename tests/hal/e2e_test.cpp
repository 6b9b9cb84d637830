// E2E protection of the safety frames (hal/protocol/e2e.hpp): the CRC-8 SAE J1850, the codec's CRC check on
// every protected message, and the per-stream receiver state machine (label fault).
#include "hal/protocol/e2e.hpp"

#include <gtest/gtest.h>

#include <cstdint>

#include "hal/protocol/wmr_protocol.hpp"

namespace p = wmr::hal::protocol;
namespace e2e = wmr::hal::protocol::e2e;
using wmr::hal::CanFrame;

namespace {

template <typename Msg>
CanFrame encoded(const Msg& m) {
  CanFrame f;
  EXPECT_EQ(p::encode(m, f), p::CodecStatus::kOk);
  return f;
}

// Decodes f as the typed message of its id; returns the codec status.
p::CodecStatus decode_any(const CanFrame& f, p::DecodeCounters& c) {
  switch (p::classify(f)) {
    case p::MessageKind::kEStop: {
      p::EStop m;
      return p::decode(f, m, c);
    }
    case p::MessageKind::kEStopReset: {
      p::EStopReset m;
      return p::decode(f, m, c);
    }
    case p::MessageKind::kMotorCommand: {
      p::MotorCommand m;
      return p::decode(f, m, c);
    }
    case p::MessageKind::kPoseXY: {
      p::PoseXY m;
      return p::decode(f, m, c);
    }
    case p::MessageKind::kPoseHeading: {
      p::PoseHeading m;
      return p::decode(f, m, c);
    }
    default:
      return p::CodecStatus::kWrongId;
  }
}

}  // namespace

// The CRC is CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF): its catalogue check value.
TEST(E2ECrc, SaeJ1850CheckValue) {
  EXPECT_EQ(e2e::crc8_sae_j1850(e2e::kCheckInput, 9), 0x4B);
  const std::uint8_t zeros[4] = {0, 0, 0, 0};
  EXPECT_EQ(e2e::crc8_sae_j1850(zeros, 4), 0x59);  // CRC-8/SAE-J1850 of four zero bytes
}

// Exactly the safety frames are protected, and their CRC is the last byte of the frame.
TEST(E2ECrc, TheSafetyFramesAreProtected) {
  for (const p::MessageSpec& m : p::kMessages) {
    const bool want = m.id == p::kIdEStop || m.id == p::kIdEStopReset || m.id == p::kIdMotorCommandBase + 1 ||
                      m.id == p::kIdMotorCommandBase + 2 || m.id == p::kIdPoseXY || m.id == p::kIdPoseHeading;
    EXPECT_EQ(m.e2e, want) << m.name;
    if (!m.e2e) continue;
    const p::SignalSpec& crc = m.signals[m.signal_count - 1];
    EXPECT_EQ(crc.name, "E2ECRC") << m.name;
    EXPECT_EQ(crc.start_bit, 8 * (m.dlc - 1)) << m.name;
    EXPECT_EQ(crc.length, 8) << m.name;
  }
}

// Every single-bit corruption of a protected frame (payload or CRC byte) is rejected as kBadCrc and
// counted; the decoded message is never written.
TEST(E2ECrc, EverySingleBitErrorIsRejectedAndCounted) {
  const CanFrame frames[] = {
      encoded(p::EStop{p::EStopReason::kSupervisor, 7}),
      encoded(p::EStopReset{9}),
      encoded(p::MotorCommand{p::Motor::kRight, 23.5, 17, p::MotorMode::kVoltage}),
      encoded(p::MotorCommand{p::Motor::kLeft, -23.5, 18, p::MotorMode::kVoltage}),
      encoded(p::PoseXY{12.3456, -7.8901, 5}),
      encoded(p::PoseHeading{1.5, 5, 90}),
  };
  std::uint64_t flips = 0;
  p::DecodeCounters c;
  for (const CanFrame& good : frames) {
    ASSERT_EQ(decode_any(good, c), p::CodecStatus::kOk);
    for (std::uint8_t byte = 0; byte < good.dlc; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        CanFrame bad = good;
        bad.data[byte] = static_cast<std::uint8_t>(bad.data[byte] ^ (1U << bit));
        const p::CodecStatus st = decode_any(bad, c);
        // A flip may also push a value out of range; it is never accepted.
        EXPECT_EQ(st, p::CodecStatus::kBadCrc) << std::hex << good.id << " byte " << int(byte) << " bit " << bit;
        ++flips;
      }
    }
  }
  EXPECT_EQ(c.bad_crc, flips);
  EXPECT_EQ(c.ok, 6U);
  p::MotorCommand mc;
  mc.voltage_V = 99.0;
  CanFrame bad = frames[2];
  bad.data[0] ^= 0x01U;
  EXPECT_EQ(p::decode(bad, mc, c), p::CodecStatus::kBadCrc);
  EXPECT_EQ(mc.voltage_V, 99.0);
}

// The data ID (CAN id) is folded into the CRC: the left driver's command copied onto the right driver's id
// (masquerade) fails, although its format is right.
TEST(E2ECrc, AFrameCopiedToAnotherIdFails) {
  CanFrame f = encoded(p::MotorCommand{p::Motor::kLeft, 24.0, 3, p::MotorMode::kVoltage});
  f.id = p::kIdMotorCommandBase + 1;
  p::DecodeCounters c;
  p::MotorCommand m;
  EXPECT_EQ(p::decode(f, m, c), p::CodecStatus::kBadCrc);
  EXPECT_EQ(c.bad_crc, 1U);
}

// The receiver: initial, in sequence, repeated, some lost, too many lost (wrong sequence), resync; counted.
TEST(E2EReceiver, SequenceStatesAreDetectedAndCounted) {
  e2e::Receiver rx;
  EXPECT_EQ(rx.on_frame(10), e2e::Status::kInitial);
  EXPECT_EQ(rx.on_frame(11), e2e::Status::kOk);
  EXPECT_EQ(rx.on_frame(11), e2e::Status::kRepeated);
  EXPECT_EQ(rx.on_frame(14), e2e::Status::kOkSomeLost);     // 2 lost
  EXPECT_EQ(rx.on_frame(19), e2e::Status::kOkSomeLost);     // max_delta 5: 4 lost
  EXPECT_EQ(rx.on_frame(25), e2e::Status::kWrongSequence);  // 6 > max_delta
  EXPECT_EQ(rx.reference(), 19);                            // one wild frame does not move the reference
  EXPECT_EQ(rx.on_frame(20), e2e::Status::kOk);             // the live stream goes on
  EXPECT_EQ(rx.on_frame(100), e2e::Status::kWrongSequence);
  EXPECT_EQ(rx.on_frame(101), e2e::Status::kResync);  // a restarted sender: followed again
  EXPECT_EQ(rx.on_frame(102), e2e::Status::kOk);
  EXPECT_EQ(rx.on_frame(0), e2e::Status::kWrongSequence);
  EXPECT_EQ(rx.on_frame(103), e2e::Status::kOk);
  EXPECT_EQ(rx.on_frame(255 + 0), e2e::Status::kWrongSequence);
  const e2e::Counters& c = rx.counters();
  EXPECT_EQ(c.initial, 1U);
  EXPECT_EQ(c.ok, 4U);
  EXPECT_EQ(c.ok_some_lost, 2U);
  EXPECT_EQ(c.repeated, 1U);
  EXPECT_EQ(c.wrong_sequence, 4U);
  EXPECT_EQ(c.resync, 1U);
  EXPECT_EQ(c.lost, 6U);
  EXPECT_EQ(c.accepted(), 7U);
  EXPECT_EQ(c.rejected(), 6U);
}

// The counter wraps at 256 without a hiccup.
TEST(E2EReceiver, CounterWraps) {
  e2e::Receiver rx;
  EXPECT_EQ(rx.on_frame(254), e2e::Status::kInitial);
  EXPECT_EQ(rx.on_frame(255), e2e::Status::kOk);
  EXPECT_EQ(rx.on_frame(0), e2e::Status::kOk);
  EXPECT_EQ(rx.on_frame(2), e2e::Status::kOkSomeLost);
}

// With the receiver's time: after a silence of n periods a step of n is in sequence (a pose stream that comes
// back is used at once); in a live stream the window stays max_delta.
TEST(E2EReceiver, TheWindowGrowsWithTheSilence) {
  e2e::Receiver rx;
  EXPECT_EQ(rx.on_frame(0, 1000), e2e::Status::kInitial);
  EXPECT_EQ(rx.on_frame(1, 1001), e2e::Status::kOk);
  EXPECT_EQ(rx.on_frame(101, 1101), e2e::Status::kOkSomeLost);     // 100 periods silent, counter +100
  EXPECT_EQ(rx.on_frame(150, 1102), e2e::Status::kWrongSequence);  // live: +49 in one period
  EXPECT_EQ(rx.on_frame(102, 1102), e2e::Status::kOk);
}

// failing(): a run of failure_run_limit unusable frames; a usable frame ends the run.
TEST(E2EReceiver, ARunOfFailuresIsFailing) {
  e2e::Receiver rx;
  EXPECT_EQ(rx.on_frame(1), e2e::Status::kInitial);
  EXPECT_EQ(rx.on_crc_error(), e2e::Status::kWrongCrc);
  EXPECT_EQ(rx.on_frame(1), e2e::Status::kRepeated);
  EXPECT_FALSE(rx.failing());
  EXPECT_EQ(rx.on_crc_error(), e2e::Status::kWrongCrc);
  EXPECT_TRUE(rx.failing());
  EXPECT_EQ(rx.failure_run(), 3U);
  EXPECT_EQ(rx.on_frame(2), e2e::Status::kOk);
  EXPECT_FALSE(rx.failing());
  EXPECT_EQ(rx.counters().wrong_crc, 2U);
}

// A replayed stream of old frames (counter 10 behind, advancing by one each period) beside the live stream:
// with the receiver's time it never resynchronises onto the replay; every replayed frame is rejected.
TEST(E2EReceiver, AReplayedStreamNeverTakesOver) {
  e2e::Receiver rx;
  for (std::uint64_t k = 0; k < 300; ++k) {
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    const e2e::Status live = rx.on_frame(c, k);
    EXPECT_TRUE(e2e::usable(live)) << k;
    if (k >= 10) {
      const e2e::Status replay = rx.on_frame(static_cast<std::uint8_t>(c - 10U), k);
      EXPECT_FALSE(e2e::usable(replay)) << k;
      EXPECT_NE(replay, e2e::Status::kResync) << k;
    }
  }
  EXPECT_EQ(rx.counters().wrong_sequence, 290U);
  EXPECT_EQ(rx.counters().accepted(), 300U);
  // The live sender restarts with another counter after 10 quiet periods: no frame re-synchronises the
  // stream; it is followed again once the silence since the last used frame (period 299) covers the jump,
  // within 256 periods, and from then on in sequence.
  std::uint64_t first_used = 0;
  for (std::uint64_t p = 310; p < 600 && first_used == 0; ++p) {
    const auto c = static_cast<std::uint8_t>((77U + (p - 310U)) & 0xFFU);
    const e2e::Status s = rx.on_frame(c, p);
    EXPECT_NE(s, e2e::Status::kResync) << p;
    if (e2e::usable(s)) first_used = p;
  }
  ASSERT_NE(first_used, 0U);
  EXPECT_GT(first_used, 320U);
  EXPECT_LE(first_used, 299U + 256U);
  const auto next = static_cast<std::uint8_t>((77U + (first_used + 1U - 310U)) & 0xFFU);
  EXPECT_EQ(rx.on_frame(next, first_used + 1U), e2e::Status::kOk);
}

// resync_after_quiet_periods (the firmware's pose streams): a sender that stalled and resumed with a
// counter jump larger than its silence (a backlog thinned by the receive path) is followed again after two
// frames in sequence once the stream had no used frame for more than N periods; a replayed stream beside a
// live one still never takes over.
TEST(E2EReceiver, AStalledSenderIsFollowedAfterTheQuietPeriod) {
  e2e::Config cfg;
  cfg.resync_after_quiet_periods = 5;
  e2e::Receiver rx(cfg);
  for (std::uint64_t k = 0; k < 100; ++k) {
    ASSERT_TRUE(e2e::usable(rx.on_frame(static_cast<std::uint8_t>(k), k))) << k;
    if (k >= 10) EXPECT_FALSE(e2e::usable(rx.on_frame(static_cast<std::uint8_t>(k - 10U), k))) << k;
  }
  EXPECT_EQ(rx.counters().resync, 0U);
  // Stalled from period 100 to 150; at 150 one backlog frame (counter 100) is used, from 151 on the sender
  // is 40 counters ahead of the time since then (its backlog was thinned out).
  ASSERT_TRUE(e2e::usable(rx.on_frame(100, 150)));
  std::uint64_t first_used = 0;
  for (std::uint64_t p = 151; p < 200 && first_used == 0; ++p) {
    const auto c = static_cast<std::uint8_t>(140U + (p - 151U));
    if (e2e::usable(rx.on_frame(c, p))) first_used = p;
  }
  EXPECT_EQ(rx.counters().resync, 1U);
  EXPECT_EQ(first_used, 157U);  // resync at 156 (quiet for 6 > 5 periods), used from the next frame on
  // Without the option the same stream is not followed until the silence covers the jump.
  e2e::Receiver strict;
  for (std::uint64_t k = 0; k < 100; ++k) (void)strict.on_frame(static_cast<std::uint8_t>(k), k);
  ASSERT_TRUE(e2e::usable(strict.on_frame(100, 150)));
  for (std::uint64_t p = 151; p < 200; ++p) {
    EXPECT_FALSE(e2e::usable(strict.on_frame(static_cast<std::uint8_t>(140U + (p - 151U)), p))) << p;
  }
}

// With time, no pair of frames re-synchronises a live stream: a forger that sends two frames in sequence
// with each other (the old candidate rule) is rejected as long as the live stream goes on.
TEST(E2EReceiver, NoFrameResynchronisesAStreamWithTime) {
  e2e::Receiver rx;
  for (std::uint64_t k = 0; k < 20; ++k) {
    EXPECT_TRUE(e2e::usable(rx.on_frame(static_cast<std::uint8_t>(k), k))) << k;
    EXPECT_FALSE(e2e::usable(rx.on_frame(static_cast<std::uint8_t>(k + 100U), k))) << k;
  }
  EXPECT_EQ(rx.counters().resync, 0U);
  EXPECT_EQ(rx.reference(), 19);
}

// The E2E latch from noise: three bad-CRC frames of a stream that never carries good frames (EStop) make it
// failing; it recovers after recover_quiet_periods without a failure (counted), and a stream that goes on
// failing stays failing.
TEST(E2EReceiver, AFailingStreamRecoversAfterAQuietTimeout) {
  e2e::Receiver rx;
  const e2e::Config cfg;
  for (std::uint64_t k = 10; k < 13; ++k) (void)rx.on_crc_error(k);
  EXPECT_TRUE(rx.failing(13));
  EXPECT_EQ(rx.counters().failures, 1U);
  EXPECT_TRUE(rx.failing(12 + cfg.recover_quiet_periods - 1));
  EXPECT_FALSE(rx.failing(12 + cfg.recover_quiet_periods));
  EXPECT_EQ(rx.counters().recoveries, 1U);
  // Continuous corruption: never recovers by time.
  for (std::uint64_t k = 100; k < 300; ++k) {
    (void)rx.on_crc_error(k);
    if (k >= 102) {
      EXPECT_TRUE(rx.failing(k)) << k;
    }
  }
  EXPECT_EQ(rx.counters().failures, 2U);
  // A good frame ends it (recover_good_frames = 1).
  EXPECT_EQ(rx.on_frame(1, 300), e2e::Status::kInitial);
  EXPECT_FALSE(rx.failing(300));
  EXPECT_EQ(rx.counters().recoveries, 2U);
}
