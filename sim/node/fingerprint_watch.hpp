// The emulator's check of the firmware's ConfigFingerprint telemetry (0x382, no E2E: any node can send it).
//
// The firmware sends it after its cycle 0 and every `every` cycles (runtime::kConfigFingerprintEveryCycles),
// one frame per such slot. A frame is judged by when it comes:
//   - outside a slot (more than `tolerance` cycles from a multiple of `every`): unexpected, counted and
//     ignored: it neither becomes the last seen fingerprint nor raises a warning;
//   - in a slot: the slot's fingerprint is ours if any frame of the slot carries ours, else the slot's first
//     frame; every further frame of the slot is counted as unexpected. A slot is settled when a frame of a
//     later slot arrives or at finish(): only then is it counted as a mismatch (and warned about), so a
//     spoofed frame ahead of the genuine one in the same slot causes no false alarm.
// What no check of an unauthenticated frame can do: tell a forger who sends in the slot from the firmware.
// A genuine mismatch can then be hidden (by a forged copy of ours) but a spoof cannot raise an alarm unless
// it is alone in the slot, i.e. the firmware sent none.
#pragma once

#include <cstdint>

namespace wmr::sim::node {

class FingerprintWatch {
 public:
  FingerprintWatch() = default;
  FingerprintWatch(std::uint32_t ours, std::uint64_t every_cycles, std::uint64_t tolerance_cycles)
      : ours_(ours), every_(every_cycles == 0 ? 1 : every_cycles), tol_(tolerance_cycles) {}

  // The result of settling a slot (returned by on_frame()/finish() for the slot that was settled).
  enum class Settled : std::uint8_t { kNone, kMatch, kMismatch };

  // A ConfigFingerprint frame at the firmware's cycle c (lockstep: exact; real time: the emulator's period).
  Settled on_frame(std::uint32_t crc, std::uint16_t rate_hz, std::uint64_t c) {
    const std::uint64_t slot = (c + every_ / 2) / every_;  // the nearest multiple of every_
    const std::uint64_t at = slot * every_;
    const std::uint64_t off = c >= at ? c - at : at - c;
    if (off > tol_) {
      ++unexpected_;
      return Settled::kNone;
    }
    Settled s = Settled::kNone;
    if (!open_ || slot != slot_) {
      s = settle();
      open_ = true;
      slot_ = slot;
      value_ = crc;
      rate_ = rate_hz;
      return s;
    }
    ++unexpected_;  // a second frame in one slot: the firmware sends one
    if (value_ != ours_ && crc == ours_) {
      value_ = crc;
      rate_ = rate_hz;
    }
    return s;
  }

  // Settles the open slot (at the end of a run).
  Settled finish() { return settle(); }

  [[nodiscard]] std::uint64_t frames() const { return frames_; }          // settled slots
  [[nodiscard]] std::uint64_t mismatches() const { return mismatches_; }  // ... whose fingerprint is not ours
  [[nodiscard]] std::uint64_t unexpected() const { return unexpected_; }  // out of slot or extra in a slot
  [[nodiscard]] std::uint32_t last() const { return last_; }              // the last settled slot's fingerprint
  [[nodiscard]] std::uint16_t last_rate_hz() const { return last_rate_; }
  [[nodiscard]] std::uint32_t ours() const { return ours_; }

 private:
  Settled settle() {
    if (!open_) return Settled::kNone;
    open_ = false;
    ++frames_;
    last_ = value_;
    last_rate_ = rate_;
    if (value_ == ours_) return Settled::kMatch;
    ++mismatches_;
    return Settled::kMismatch;
  }

  std::uint32_t ours_ = 0;
  std::uint64_t every_ = 1;
  std::uint64_t tol_ = 0;
  bool open_ = false;
  std::uint64_t slot_ = 0;
  std::uint32_t value_ = 0;
  std::uint16_t rate_ = 0;
  std::uint16_t last_rate_ = 0;
  std::uint64_t frames_ = 0;
  std::uint64_t mismatches_ = 0;
  std::uint64_t unexpected_ = 0;
  std::uint32_t last_ = 0;
};

}  // namespace wmr::sim::node
