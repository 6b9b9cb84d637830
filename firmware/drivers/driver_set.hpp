// DriverSet: the configured driver profile (driver_profile.hpp describes the contract). One object of every
// profile class lives here (static storage inside FirmwareCycle, no heap); the configured kind selects
// which one every call goes to, by a switch (no virtual calls, the calls inline). FirmwareCycle and the
// loop talk to the drivers only through this class.
//
// Adding a profile: #include its header, add its Params to DriverConfig, its object to the
// members, and one `case ProfileKind::kX: return x_.f(...)` line to each member function below.
#pragma once

#include "firmware/drivers/cia402_profile.hpp"
#include "firmware/drivers/driver_profile.hpp"
#include "firmware/drivers/native_profile.hpp"
#include "firmware/drivers/vesc_profile.hpp"

namespace wmr::drivers {

// Whether this build has the profile.
[[nodiscard]] constexpr bool profile_available(ProfileKind k) {
  return k == ProfileKind::kNative || k == ProfileKind::kVesc || k == ProfileKind::kCia402;
}

struct DriverConfig {
  ProfileKind kind = ProfileKind::kNative;
  NativeParams native{};
  VescParams vesc{};
  Cia402Params cia402{};
};

class DriverSet {
 public:
  explicit DriverSet(const DriverConfig& config = DriverConfig{})
      : kind_(config.kind), native_(config.native), vesc_(config.vesc), cia402_(config.cia402) {}

  [[nodiscard]] ProfileKind kind() const { return kind_; }

  bool take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode) {
    switch (kind_) {
      case ProfileKind::kNative: return native_.take(f, ctx, decode);
      case ProfileKind::kVesc: return vesc_.take(f, ctx, decode);
      case ProfileKind::kCia402: return cia402_.take(f, ctx, decode);
      default: return false;
    }
  }
  std::size_t emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out) {
    switch (kind_) {
      case ProfileKind::kNative: return native_.emit(k, cmd, out);
      case ProfileKind::kVesc: return vesc_.emit(k, cmd, out);
      case ProfileKind::kCia402: return cia402_.emit(k, cmd, out);
      default: return 0;
    }
  }
  [[nodiscard]] WheelHealth health(std::size_t wheel, std::uint64_t k) const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.health(wheel, k);
      case ProfileKind::kVesc: return vesc_.health(wheel, k);
      case ProfileKind::kCia402: return cia402_.health(wheel, k);
      default: return WheelHealth{};  // never seen: the supervisor never drives
    }
  }
  [[nodiscard]] bool ready() const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.ready();
      case ProfileKind::kVesc: return vesc_.ready();
      case ProfileKind::kCia402: return cia402_.ready();
      default: return false;
    }
  }
  [[nodiscard]] unsigned answer_bits(const hal::CanFrame& f, std::uint64_t k) const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.answer_bits(f, k);
      case ProfileKind::kVesc: return vesc_.answer_bits(f, k);
      case ProfileKind::kCia402: return cia402_.answer_bits(f, k);
      default: return 0U;
    }
  }
  [[nodiscard]] unsigned answer_mask() const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.answer_mask();
      case ProfileKind::kVesc: return vesc_.answer_mask();
      case ProfileKind::kCia402: return cia402_.answer_mask();
      default: return 3U;
    }
  }
  std::size_t shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.shutdown(k, out);
      case ProfileKind::kVesc: return vesc_.shutdown(k, out);
      case ProfileKind::kCia402: return cia402_.shutdown(k, out);
      default: return 0;
    }
  }
  [[nodiscard]] std::uint32_t status_stale_cycles(std::uint32_t fallback) const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.status_stale_cycles(fallback);
      case ProfileKind::kVesc: return vesc_.status_stale_cycles(fallback);
      case ProfileKind::kCia402: return cia402_.status_stale_cycles(fallback);
      default: return fallback;
    }
  }
  [[nodiscard]] const DriverCounters& counters() const {
    switch (kind_) {
      case ProfileKind::kNative: return native_.counters();
      case ProfileKind::kVesc: return vesc_.counters();
      case ProfileKind::kCia402: return cia402_.counters();
      default: return native_.counters();
    }
  }

  // The raw position counter of wheel i (native EncoderTicks, VESC STATUS_5 tachometer, CiA 402 position
  // actual value: signed 32 bits, wrapping) and whether one was received; the data's age is
  // health(wheel, k).status_age_cycles. Wheel odometry reads it (firmware/localisation/wheel_odometry.hpp).
  [[nodiscard]] bool position_counts(std::size_t wheel, std::uint64_t k, std::int32_t& counts) const {
    switch (kind_) {
      case ProfileKind::kNative:
        counts = native_.encoder_ticks(wheel);
        return native_.health(wheel, k).position_valid;
      case ProfileKind::kVesc:
        counts = vesc_.tachometer(wheel);
        return vesc_.health(wheel, k).bus_voltage_valid;  // set by the first STATUS_5, which carries the tachometer
      case ProfileKind::kCia402: {
        const WheelHealth h = cia402_.health(wheel, k);
        counts = static_cast<std::int32_t>(h.position_rad);  // the drive's 0x6064 increments, exact in a double
        return h.position_valid;
      }
      default: return false;
    }
  }

  [[nodiscard]] const NativeProfile& native() const { return native_; }
  [[nodiscard]] const VescProfile& vesc() const { return vesc_; }
  [[nodiscard]] const Cia402Profile& cia402() const { return cia402_; }

  // The loop's SYNC of cycle k: the native Sync (wmr.dbc, counter k mod 256) or, for cia402, the CiA 301
  // SYNC whose counter steps by one per SYNC (1 + (k mod 240) in lockstep). Same id 0x080, DLC 1.
  [[nodiscard]] hal::CanFrame sync_frame(std::uint64_t k) const {
    if (kind_ == ProfileKind::kCia402) return cia402_.producer_sync(k);
    hal::CanFrame f;
    (void)hal::protocol::encode(hal::protocol::Sync{static_cast<std::uint8_t>(k & 0xFFU)}, f);
    return f;
  }

 private:
  ProfileKind kind_;
  NativeProfile native_;
  VescProfile vesc_;
  Cia402Profile cia402_;
};

}  // namespace wmr::drivers
