// End-to-end (E2E) protection of the safety frames (EStop, EStopReset, MotorCommandR/L, PoseXY,
// PoseHeading), in the style of AUTOSAR E2E Profile 1 (see hal/protocol/README.md, "E2E protection"):
//
//  - CRC: CRC-8 SAE J1850, polynomial 0x1D (x^8 + x^4 + x^3 + x^2 + 1), initial value 0xFF, final XOR
//    0xFF, not reflected (check value of "123456789" = 0x4B; AUTOSAR Crc_CalculateCRC8). It runs over the
//    data ID (the 11-bit CAN id as 16 bits: low byte, then high byte; Profile 1 data ID mode "both") and then
//    every payload byte except the CRC byte itself. The CRC is the last byte of every protected frame.
//    Folding the id in means a frame copied onto another id (masquerade: MotorCommandL sent as
//    MotorCommandR) fails the check.
//  - Alive counter: the frame's existing 8-bit sequence counter (CommandCounter, PoseCounter, EStopCounter,
//    ResetCounter). Profile 1 uses a 4-bit counter (0..14); ours is 8 bits (0..255, wraps) because these
//    counters already pair frames with Sync(k) and with each other, and a 5.12 s window (256 periods)
//    makes a replayed old frame far less likely to land in sequence than a 0.3 s one.
//
// The receiver is a small state machine per stream (one per sender and id), no heap:
//   first CRC-valid frame            -> kInitial        (used; the counter becomes the reference)
//   delta = counter - reference (mod 256):
//     0                              -> kRepeated       (not used)
//     1                              -> kOk             (used)
//     2 .. window                    -> kOkSomeLost     (used; delta - 1 frames counted as lost)
//     > window                       -> kWrongSequence  (not used; "lost too many"). The reference stays.
//                                       Without time (now_period = kNoTime) the counter becomes a resync
//                                       candidate: a next frame in sequence with the candidate -> kResync (not
//                                       used, the candidate becomes the reference). With time there is no
//                                       resynchronisation by a frame at all (see below).
//   CRC wrong (reported by the codec)-> kWrongCrc       (not used; the state does not change)
// window = max_delta, or - when the caller passes the receiver's time in periods (now_period: the firmware's
// cycle k, the driver's step) - the periods since the last used frame + 1 if that is larger: a periodic
// sender's counter advances once per period, so after a silence of n periods a step of n + 1 is expected
// (a stream that comes back after a pose loss is used at once), while a live stream only accepts small
// steps. The reference only ever moves by progress that the receiver's own time allows: no frame, however
// it is crafted, re-synchronises a stream (an unauthenticated frame must not move the reference). A sender
// that restarted with another counter is followed again once the silence since the last used frame covers
// the jump (at most 256 periods), or - for a stream configured with resync_after_quiet_periods (the
// firmware's pose streams) - after two frames in sequence once that many periods passed without a used frame.
// failing(now_period): the stream entered the failing state - failure_run_limit unusable frames in a row (a
// flood of spoofed frames, a corrupting transceiver) - and has not recovered yet. It recovers after
// recover_good_frames usable frames in a row, or (with time) after recover_quiet_periods periods without an
// unusable frame: a stream that never carries good frames (EStop, EStopReset) is not latched by a few
// corrupted frames until a restart, while a stream that goes on failing stays failing. Both the entries and
// the recoveries are counted (Counters::failures, recoveries). The firmware's FaultReason 14.
#pragma once

#include <cstddef>
#include <cstdint>

namespace wmr::hal::protocol::e2e {

inline constexpr std::uint8_t kCrcPolynomial = 0x1D;  // CRC-8 SAE J1850
inline constexpr std::uint8_t kCrcInitial = 0xFF;
inline constexpr std::uint8_t kCrcXorOut = 0xFF;

// CRC-8 SAE J1850 over bytes, starting from register value crc (no final XOR): chain calls, then XOR.
[[nodiscard]] constexpr std::uint8_t crc8_update(std::uint8_t crc, const std::uint8_t* data, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<std::uint8_t>(crc ^ data[i]);
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x80U) != 0U ? static_cast<std::uint8_t>((crc << 1U) ^ kCrcPolynomial)
                                : static_cast<std::uint8_t>(crc << 1U);
    }
  }
  return crc;
}

// The plain CRC-8 SAE J1850 of a byte string (init 0xFF, xorout 0xFF).
[[nodiscard]] constexpr std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t n) {
  return static_cast<std::uint8_t>(crc8_update(kCrcInitial, data, n) ^ kCrcXorOut);
}

// The E2E CRC of a protected frame: data ID (CAN id low byte, high byte), then payload[0 .. dlc-2].
[[nodiscard]] constexpr std::uint8_t frame_crc(std::uint32_t can_id, const std::uint8_t* payload, std::size_t dlc) {
  const std::uint8_t id_bytes[2] = {static_cast<std::uint8_t>(can_id & 0xFFU),
                                    static_cast<std::uint8_t>((can_id >> 8U) & 0xFFU)};
  std::uint8_t crc = crc8_update(kCrcInitial, id_bytes, 2);
  crc = crc8_update(crc, payload, dlc > 0 ? dlc - 1 : 0);
  return static_cast<std::uint8_t>(crc ^ kCrcXorOut);
}

inline constexpr std::uint8_t kCheckInput[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
static_assert(crc8_sae_j1850(kCheckInput, 9) == 0x4B, "CRC-8 SAE J1850 check value");

enum class Status : std::uint8_t {
  kInitial = 0,    // first valid frame of the stream: used
  kOk,             // counter advanced by one: used
  kOkSomeLost,     // advanced by 2..max_delta: used, frames lost in between
  kWrongCrc,       // CRC mismatch: not used
  kRepeated,       // same counter as the last used frame: not used
  kWrongSequence,  // jumped by more than max_delta ("lost too many"): not used
  kResync,         // in sequence with the last wrong-sequence frame: not used, becomes the reference
};

[[nodiscard]] constexpr bool usable(Status s) {
  return s == Status::kInitial || s == Status::kOk || s == Status::kOkSomeLost;
}

[[nodiscard]] constexpr const char* to_string(Status s) {
  switch (s) {
    case Status::kInitial:
      return "initial";
    case Status::kOk:
      return "ok";
    case Status::kOkSomeLost:
      return "ok_some_lost";
    case Status::kWrongCrc:
      return "wrong_crc";
    case Status::kRepeated:
      return "repeated";
    case Status::kWrongSequence:
      return "wrong_sequence";
    case Status::kResync:
      return "resync";
  }
  return "unknown";
}

struct Config {
  // Largest accepted counter step: 5 periods (100 ms at 50 Hz, the drivers' command watchdog): a stream
  // that lost more than that is stale anyway.
  std::uint8_t max_delta = 5;
  // failing() after this many unusable frames in a row.
  std::uint8_t failure_run_limit = 3;
  // A failing stream recovers after this many usable frames in a row ...
  std::uint8_t recover_good_frames = 1;
  // ... or after this many periods without an unusable frame (50 periods = 1 s at 50 Hz: a burst of noise
  // stops the robot for a second, not until a restart).
  std::uint32_t recover_quiet_periods = 50;
  // With time: 0 = a frame never re-synchronises the stream. N > 0 = a sender whose counter jumped is
  // followed again after two frames in sequence with each other, once no frame of the stream was used for
  // more than N periods (its own source went quiet: a sender that stalled and resumed with a backlog the
  // receive path thinned out). A replayed stream beside a live one never takes over (the live stream keeps
  // the reference in use); a forger who silences the real sender can (the stream is unauthenticated).
  std::uint32_t resync_after_quiet_periods = 0;
};

// Counters only grow.
struct Counters {
  std::uint64_t initial = 0;
  std::uint64_t ok = 0;
  std::uint64_t ok_some_lost = 0;
  std::uint64_t wrong_crc = 0;
  std::uint64_t repeated = 0;
  std::uint64_t wrong_sequence = 0;
  std::uint64_t resync = 0;
  std::uint64_t lost = 0;        // frames skipped inside accepted steps (delta - 1)
  std::uint64_t failures = 0;    // entries into the failing state
  std::uint64_t recoveries = 0;  // ... and recoveries from it (good frames or a quiet timeout)

  [[nodiscard]] std::uint64_t accepted() const { return initial + ok + ok_some_lost; }
  [[nodiscard]] std::uint64_t rejected() const { return wrong_crc + repeated + wrong_sequence + resync; }
  void add(const Counters& o) {
    initial += o.initial;
    ok += o.ok;
    ok_some_lost += o.ok_some_lost;
    wrong_crc += o.wrong_crc;
    repeated += o.repeated;
    wrong_sequence += o.wrong_sequence;
    resync += o.resync;
    lost += o.lost;
    failures += o.failures;
    recoveries += o.recoveries;
  }
};

class Receiver {
 public:
  constexpr Receiver() = default;
  explicit constexpr Receiver(const Config& c) : config_(c) {}

  // A frame whose CRC checked (the codec decoded it): the sequence decides. now_period: the receiver's
  // time in periods (monotonic), or kNoTime (window = max_delta).
  static constexpr std::uint64_t kNoTime = ~std::uint64_t{0};
  Status on_frame(std::uint8_t counter, std::uint64_t now_period = kNoTime) {
    Status s = Status::kInitial;
    if (!have_ref_) {
      have_ref_ = true;
      ref_ = counter;
      ref_period_ = now_period;
    } else {
      const auto d = static_cast<std::uint8_t>(counter - ref_);
      std::uint64_t window = config_.max_delta;
      if (now_period != kNoTime && ref_period_ != kNoTime && now_period >= ref_period_ &&
          now_period - ref_period_ + 1U > window) {
        window = now_period - ref_period_ + 1U;
      }
      if (d == 0U) {
        s = Status::kRepeated;
      } else if (d <= window) {
        s = d == 1U ? Status::kOk : Status::kOkSomeLost;
        counters_.lost += static_cast<std::uint64_t>(d - 1U);
        ref_ = counter;
        ref_period_ = now_period;
        have_candidate_ = false;
      } else if (resync_allowed(now_period) && have_candidate_ &&
                 static_cast<std::uint8_t>(counter - candidate_) >= 1U &&
                 static_cast<std::uint8_t>(counter - candidate_) <= config_.max_delta) {
        // A sender that restarted is followed after two frames in sequence: without time always, with
        // time only after resync_after_quiet_periods without a used frame (Config).
        s = Status::kResync;
        ref_ = counter;
        ref_period_ = now_period;
        have_candidate_ = false;
      } else {
        s = Status::kWrongSequence;
        candidate_ = counter;
        have_candidate_ = true;
      }
    }
    return note(s, now_period);
  }

  // A frame of this stream whose CRC failed.
  Status on_crc_error(std::uint64_t now_period = kNoTime) { return note(Status::kWrongCrc, now_period); }

  // The failing state (see the file comment) at the receiver's time now_period (kNoTime: no quiet timeout).
  [[nodiscard]] bool failing(std::uint64_t now_period = kNoTime) {
    if (failing_ && now_period != kNoTime && last_failure_period_ != kNoTime && now_period >= last_failure_period_ &&
        now_period - last_failure_period_ >= config_.recover_quiet_periods) {
      failing_ = false;
      failure_run_ = 0;
      ++counters_.recoveries;
    }
    return failing_;
  }
  [[nodiscard]] std::uint32_t failure_run() const { return failure_run_; }
  [[nodiscard]] const Counters& counters() const { return counters_; }
  [[nodiscard]] bool has_reference() const { return have_ref_; }
  [[nodiscard]] std::uint8_t reference() const { return ref_; }

 private:
  [[nodiscard]] bool resync_allowed(std::uint64_t now_period) const {
    if (now_period == kNoTime) return true;
    return config_.resync_after_quiet_periods > 0U && ref_period_ != kNoTime && now_period >= ref_period_ &&
           now_period - ref_period_ > config_.resync_after_quiet_periods;
  }
  Status note(Status s, std::uint64_t now_period) {
    switch (s) {
      case Status::kInitial:
        ++counters_.initial;
        break;
      case Status::kOk:
        ++counters_.ok;
        break;
      case Status::kOkSomeLost:
        ++counters_.ok_some_lost;
        break;
      case Status::kWrongCrc:
        ++counters_.wrong_crc;
        break;
      case Status::kRepeated:
        ++counters_.repeated;
        break;
      case Status::kWrongSequence:
        ++counters_.wrong_sequence;
        break;
      case Status::kResync:
        ++counters_.resync;
        break;
    }
    if (usable(s)) {
      failure_run_ = 0;
      if (good_run_ < 0xFFFFFFFFU) ++good_run_;
      if (failing_ && good_run_ >= config_.recover_good_frames) {
        failing_ = false;
        ++counters_.recoveries;
      }
    } else {
      good_run_ = 0;
      last_failure_period_ = now_period;
      if (failure_run_ < 0xFFFFFFFFU) ++failure_run_;
      if (!failing_ && failure_run_ >= config_.failure_run_limit) {
        failing_ = true;
        ++counters_.failures;
      }
    }
    return s;
  }

  Config config_{};
  Counters counters_{};
  bool have_ref_ = false;
  std::uint8_t ref_ = 0;
  std::uint64_t ref_period_ = kNoTime;  // now_period of the reference frame
  bool have_candidate_ = false;
  std::uint8_t candidate_ = 0;
  std::uint32_t failure_run_ = 0;
  std::uint32_t good_run_ = 0;
  bool failing_ = false;
  std::uint64_t last_failure_period_ = kNoTime;  // now_period of the last unusable frame
};

}  // namespace wmr::hal::protocol::e2e
