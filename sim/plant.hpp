// Plant: the emulated robot. Motor drivers (saturation |u| <= u_max), the full WMR dynamics of
// wmr_model.hpp integrated under a zero-order-hold command, and a localisation system that measures
// y = h(q) + noise and the heading. One object per robot; reusable by the in-process closed loop, by a
// CAN emulator node and by tests:
//   Plant plant(params, options, initial_pose);
//   plant.advance(dt_s, u_cmd_V);   // drivers clamp u_cmd_V, then integrate dt_s with the held voltages
//   plant.measure();                // noisy y and heading at the current time (draws from the RNG)
#pragma once

#include <array>
#include <cstdint>

#include "firmware/control/measurement.hpp"
#include "sim/plant_params.hpp"
#include "sim/rng.hpp"
#include "sim/wmr_model.hpp"

namespace wmr::sim {

enum class Integrator : std::uint8_t {
  kRk4 = 0,    // classic 4th-order Runge-Kutta with step `step_s` (default 1 ms)
  kEuler = 1,  // forward Euler with step `step_s` (the paper's method uses 20 ms)
};

struct PlantOptions {
  Integrator integrator = Integrator::kRk4;
  double step_s = 1e-3;    // integration step; advance(dt) takes ceil(dt/step) equal sub-steps
  ModelOptions model{};    // which Eq. 52 terms are on
  std::uint64_t seed = 1;  // localisation noise seed
};

struct PlantState {
  Vec3 q = Vec3::Zero();  // [x0_m, y0_m, phi_rad]
  Vec2 v = Vec2::Zero();  // [v1 m/s, v2 rad/s]
  double t_s = 0.0;
  // Wheel angles [right, left] (rad, forwards > 0) since the start: the wheel rates of Eq. 48 (X1 v, this
  // plant's r and b) integrated by the trapezoid rule over every integration sub-step (the drivers'
  // encoders, sim/wheel_encoders.hpp). They do not feed back into q or v.
  std::array<double, 2> wheel_rad{0.0, 0.0};
};

class Plant {
 public:
  Plant(const PlantParams& params, const PlantOptions& options, const Vec3& initial_pose);

  [[nodiscard]] const PlantState& state() const { return state_; }
  [[nodiscard]] const PlantParams& params() const { return params_; }
  [[nodiscard]] const PlantOptions& options() const { return options_; }

  // Set the whole state (tests, or a node that restarts).
  void set_state(const PlantState& s) { state_ = s; }

  // Driver model: clamp each voltage to [-u_max, u_max]. NaN commands give 0 V (a driver refuses them).
  [[nodiscard]] Vec2 saturate(const Vec2& u_cmd_V) const;

  // Hold u_cmd_V (after the driver clamp) for dt_s and integrate. Returns the applied voltages u_as.
  Vec2 advance(double dt_s, const Vec2& u_cmd_V);
  // Torque-source actuators (CiA 402 cyclic synchronous torque): hold the wheel torques tau_a for dt_s and
  // integrate Eqs. 1, 2, 52 with them (torque_model_rate: no Eq. 3, no back-EMF). Non-finite torques are 0.
  // applied_voltage_V() is then the voltage equivalent tau_a / ka1 (for logs), not a voltage.
  // bus_limit_V > 0: the drive cannot exceed that armature voltage (torque_model_rate), which bounds the speed
  // as a real drive's supply does; 0: an ideal torque source.
  void advance_torque(double dt_s, const Vec2& tau_a_Nm, double bus_limit_V = 0.0);

  // True output y = h(q) (Eq. 49), noiseless.
  [[nodiscard]] Vec2 output() const;

  // Localisation: y = h(q) + N(0, sigma^2 I) and phi + N(0, sigma_phi^2). Draws x-noise, then y-noise
  // (then heading noise if enabled), so the sequence depends only on the seed and the call count.
  [[nodiscard]] control::Measurement measure();

  // Applied (saturated) voltages of the last advance().
  [[nodiscard]] const Vec2& applied_voltage_V() const { return u_as_V_; }

 private:
  // advance()/advance_torque(): ceil(dt/step) equal sub-steps x = step(t, x, h) from the current state.
  template <class Step>
  void integrate(double dt_s, const Step& step);

  PlantParams params_;
  PlantOptions options_;
  PlantState state_;
  Rng rng_;
  Vec2 u_as_V_ = Vec2::Zero();
};

// One integration step of x' = f(t, x, u) with u held (exposed for the convergence test).
[[nodiscard]] Vec5 integrate_step(const PlantParams& p, const ModelOptions& o, Integrator method, double t_s,
                                  const Vec5& x, const Vec2& u_as_V, double h_s);
// The same with the wheel torques held (torque_model_rate).
[[nodiscard]] Vec5 integrate_step_torque(const PlantParams& p, const ModelOptions& o, Integrator method, double t_s,
                                         const Vec5& x, const Vec2& tau_a_Nm, double h_s, double bus_limit_V = 0.0);

}  // namespace wmr::sim
