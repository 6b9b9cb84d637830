// The emulated drivers' wheel encoders: the wheel angles of the plant, integrated from the wheel rates of
// Eq. 48 (X1 v, the plant's true r and b) by the trapezoid rule over each integration step, and the
// position counter a driver reports: round(angle / 2 pi * counts_per_wheel_rev), wrapped to a signed
// 32-bit counter (quantised and wrapping as a real driver's). One definition for the CAN emulator
// (sim/node/emulator_node.cpp) and the in-process loop (sim/closed_loop.cpp), so that a lockstep run on
// wheel odometry and wmr-sim on wheel odometry see the same counts bit for bit. Host-only.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "sim/plant_params.hpp"
#include "sim/wmr_model.hpp"

namespace wmr::sim {

struct WheelEncoders {
  std::array<double, 2> angle_rad{0.0, 0.0};  // right, left: wheel angles since the start (forwards > 0)

  // One step of dt_s from pseudo-velocities v0 to v1 ([v m/s, omega rad/s]).
  void advance(const PlantParams& p, const Vec2& v0, const Vec2& v1, double dt_s) {
    for (int i = 0; i < 2; ++i) {
      const double sign = i == 0 ? 1.0 : -1.0;
      const double w0 = (v0(0) + sign * p.half_track_m * v0(1)) / p.wheel_radius_m;
      const double w1 = (v1(0) + sign * p.half_track_m * v1(1)) / p.wheel_radius_m;
      angle_rad[static_cast<std::size_t>(i)] += 0.5 * (w0 + w1) * dt_s;
    }
  }

  // The unwrapped count of wheel i at the given resolution.
  [[nodiscard]] std::int64_t count64(int i, double counts_per_wheel_rev) const {
    return std::llround(angle_rad[static_cast<std::size_t>(i)] / (2.0 * std::numbers::pi) * counts_per_wheel_rev);
  }
  // The reported 32-bit counter (wraps modulo 2^32).
  [[nodiscard]] static std::int32_t wrap32(std::int64_t v) {
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(v) & 0xFFFFFFFFULL));
  }
  [[nodiscard]] std::int32_t counts(int i, double counts_per_wheel_rev) const {
    return wrap32(count64(i, counts_per_wheel_rev));
  }
};

}  // namespace wmr::sim
