// The emulated drivers' position counters: round(wheel angle / 2 pi * counts_per_wheel_rev) of the plant's
// wheel angles (sim::PlantState::wheel_rad: X1 v of Eq. 48 integrated over every integration sub-step),
// wrapped to a signed 32-bit counter: quantised and wrapping as a real driver's. One definition for the CAN
// emulator (sim/node/emulator_node.cpp) and the in-process loop (sim/closed_loop.cpp), so that a lockstep
// run on wheel odometry and wmr-sim on wheel odometry see the same counts bit for bit. Host-only.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace wmr::sim {

// The unwrapped count of a wheel angle at the given resolution.
[[nodiscard]] inline std::int64_t encoder_count64(double wheel_rad, double counts_per_wheel_rev) {
  return std::llround(wheel_rad / (2.0 * std::numbers::pi) * counts_per_wheel_rev);
}
// The reported 32-bit counter (wraps modulo 2^32).
[[nodiscard]] inline std::int32_t wrap_counter32(std::int64_t v) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(v) & 0xFFFFFFFFULL));
}
[[nodiscard]] inline std::int32_t encoder_counts(double wheel_rad, double counts_per_wheel_rev) {
  return wrap_counter32(encoder_count64(wheel_rad, counts_per_wheel_rev));
}

}  // namespace wmr::sim
