// DriverSet: the configured driver profile (driver_profile.hpp states the contract, the concept
// DriverProfile). It holds that profile alone, in place, in a std::variant (static storage inside
// FirmwareCycle, no heap); every call goes to it by a switch on the configured kind without `default:`, so
// -Wswitch names a profile a call does not handle (no virtual calls, no std::visit: no bad_variant_access
// path, the calls inline). FirmwareCycle and the loop talk to the drivers only through this class.
//
// Adding a profile: #include its header, add its Params to DriverConfig, its class to Profiles, its kind to
// ProfileKind (driver_profile.hpp) and to the switch in dispatch(); the compiler then points at what is
// missing (the static_assert below, -Wswitch).
#pragma once

#include "firmware/drivers/cia402_profile.hpp"
#include "firmware/drivers/driver_profile.hpp"
#include "firmware/drivers/native_profile.hpp"
#include "firmware/drivers/vesc_profile.hpp"

#include <cstddef>
#include <type_traits>
#include <variant>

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

static_assert(DriverProfile<NativeProfile>);
static_assert(DriverProfile<VescProfile>);
static_assert(DriverProfile<Cia402Profile>);

class DriverSet {
 private:
  // Alternative i is the profile of ProfileKind value i (kind_of, make and dispatch rely on it).
  using Profiles = std::variant<NativeProfile, VescProfile, Cia402Profile>;
  static_assert(std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(ProfileKind::kNative), Profiles>,
                               NativeProfile>);
  static_assert(
      std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(ProfileKind::kVesc), Profiles>, VescProfile>);
  static_assert(std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(ProfileKind::kCia402), Profiles>,
                               Cia402Profile>);

  [[nodiscard]] static ProfileKind kind_of(const Profiles& p) { return static_cast<ProfileKind>(p.index()); }

  [[nodiscard]] static Profiles make(const DriverConfig& c) {
    switch (c.kind) {
      case ProfileKind::kNative:
        return Profiles(std::in_place_type<NativeProfile>, c.native);
      case ProfileKind::kVesc:
        return Profiles(std::in_place_type<VescProfile>, c.vesc);
      case ProfileKind::kCia402:
        return Profiles(std::in_place_type<Cia402Profile>, c.cia402);
    }
    return Profiles(std::in_place_type<NativeProfile>, c.native);  // not a ProfileKind value: native
  }

  // f(the held profile). The variant's index is always one of the cases: it is built by make() and never
  // assigned, and without exceptions it cannot become valueless.
  template <typename Self, typename F>
  static decltype(auto) dispatch(Self& v, F&& f) {
    switch (kind_of(v)) {
      case ProfileKind::kNative:
        return f(*std::get_if<NativeProfile>(&v));
      case ProfileKind::kVesc:
        return f(*std::get_if<VescProfile>(&v));
      case ProfileKind::kCia402:
        return f(*std::get_if<Cia402Profile>(&v));
    }
    __builtin_unreachable();
  }

 public:
  explicit DriverSet(const DriverConfig& config = DriverConfig{}) : profile_(make(config)) {}

  [[nodiscard]] ProfileKind kind() const { return kind_of(profile_); }

  bool take(const hal::CanFrame& f, const RxContext& ctx, hal::protocol::DecodeCounters& decode) {
    return dispatch(profile_, [&](auto& p) { return p.take(f, ctx, decode); });
  }
  std::size_t emit(std::uint64_t k, const DriverCommand& cmd, std::span<hal::CanFrame> out) {
    return dispatch(profile_, [&](auto& p) { return p.emit(k, cmd, out); });
  }
  [[nodiscard]] WheelHealth health(std::size_t wheel, std::uint64_t k) const {
    return dispatch(profile_, [&](const auto& p) { return p.health(wheel, k); });
  }
  [[nodiscard]] bool ready() const {
    return dispatch(profile_, [](const auto& p) { return p.ready(); });
  }
  [[nodiscard]] unsigned answer_bits(const hal::CanFrame& f, std::uint64_t k) const {
    return dispatch(profile_, [&](const auto& p) { return p.answer_bits(f, k); });
  }
  [[nodiscard]] unsigned answer_mask() const {
    return dispatch(profile_, [](const auto& p) { return p.answer_mask(); });
  }
  std::size_t shutdown(std::uint64_t k, std::span<hal::CanFrame> out) const {
    return dispatch(profile_, [&](const auto& p) { return p.shutdown(k, out); });
  }
  [[nodiscard]] std::uint32_t status_stale_cycles(std::uint32_t fallback) const {
    return dispatch(profile_, [&](const auto& p) { return p.status_stale_cycles(fallback); });
  }
  [[nodiscard]] const DriverCounters& counters() const {
    return dispatch(profile_, [](const auto& p) -> const DriverCounters& { return p.counters(); });
  }
  // What f is to the configured profile (driver_profile.hpp FrameClass).
  [[nodiscard]] FrameClass classify(const hal::CanFrame& f) const {
    return dispatch(profile_, [&](const auto& p) { return p.classify(f); });
  }

  // The raw position counter of wheel i (native EncoderTicks, VESC STATUS_5 tachometer, CiA 402 position
  // actual value: signed 32 bits, wrapping) and whether one was received; the data's age is
  // health(wheel, k).status_age_cycles. Wheel odometry reads it (firmware/localisation/wheel_odometry.hpp).
  [[nodiscard]] bool position_counts(std::size_t wheel, std::uint64_t k, std::int32_t& counts) const {
    if (const auto* n = std::get_if<NativeProfile>(&profile_)) {
      counts = n->encoder_ticks(wheel);
      return n->health(wheel, k).position_valid;
    }
    if (const auto* v = std::get_if<VescProfile>(&profile_)) {
      counts = v->tachometer(wheel);
      return v->health(wheel, k).bus_voltage_valid;  // set by the first STATUS_5, which carries the tachometer
    }
    if (const auto* c = std::get_if<Cia402Profile>(&profile_)) {
      const WheelHealth h = c->health(wheel, k);
      counts = static_cast<std::int32_t>(h.position_rad);  // the drive's 0x6064 increments, exact in a double
      return h.position_valid;
    }
    return false;
  }

  // The configured profile's own interface (nullptr when another profile is configured).
  [[nodiscard]] const NativeProfile* native() const { return std::get_if<NativeProfile>(&profile_); }
  [[nodiscard]] const VescProfile* vesc() const { return std::get_if<VescProfile>(&profile_); }
  [[nodiscard]] const Cia402Profile* cia402() const { return std::get_if<Cia402Profile>(&profile_); }

  // The loop's SYNC of cycle k: the native Sync (wmr.dbc, counter k mod 256) or, for cia402, the CiA 301
  // SYNC whose counter steps by one per SYNC (1 + (k mod 240) in lockstep). Same id 0x080, DLC 1.
  [[nodiscard]] hal::CanFrame sync_frame(std::uint64_t k) const {
    if (const auto* c = std::get_if<Cia402Profile>(&profile_)) return c->producer_sync(k);
    hal::CanFrame f;
    (void)hal::protocol::encode(hal::protocol::Sync{static_cast<std::uint8_t>(k & 0xFFU)}, f);
    return f;
  }

 private:
  Profiles profile_;
};

}  // namespace wmr::drivers
