// Test support: the emulator node (sim/node) answering a scenario in lockstep on its own thread, over an
// in-process bus, for the loop tests that run the real firmware loop against it.
//
//   LockstepEmulator emu(emu_bus, *scenario, kSteps);   // starts answering Sync(k) at once
//   ... run_loop(cycle, fw_bus, ...) ...
//   EXPECT_EQ(emu.join(), 0);                            // the emulator's exit status
#pragma once

#include <cstdint>
#include <thread>

#include "firmware/control/tracking_controller.hpp"
#include "hal/can/can_bus.hpp"
#include "hal/clock/clock.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/plant.hpp"
#include "sim/scenario.hpp"

namespace wmr::runtime {

class LockstepEmulator {
 public:
  static constexpr double kIdleTimeout_s = 10.0;  // gives up on a silent firmware after this

  // spin_ns: the emulator's lockstep busy-poll (EmulatorOptions::lockstep_spin_ns).
  LockstepEmulator(hal::CanBus& bus, const sim::Scenario& scenario, std::uint64_t steps, std::int64_t spin_ns = 0)
      : plant_(sim::PlantParams{}, sim::PlantOptions{}, scenario.initial_pose),
        controller_(sim::scenario_controller(scenario, control::ControllerKind::kSofbc, 1.0)),
        emu_(plant_, controller_.trajectory, options(steps, spin_ns)),
        thread_([this, &bus] { rc_ = emu_.run(bus, clock_, nullptr); }) {}
  LockstepEmulator(const LockstepEmulator&) = delete;
  LockstepEmulator& operator=(const LockstepEmulator&) = delete;
  ~LockstepEmulator() {
    if (thread_.joinable()) thread_.join();
  }

  // Waits for the emulator to finish; its exit status.
  int join() {
    if (thread_.joinable()) thread_.join();
    return rc_;
  }
  [[nodiscard]] const sim::node::Emulator& emulator() const { return emu_; }
  // The controller configuration of the scenario (the reference the emulator's rows carry).
  [[nodiscard]] const control::ControllerConfig& controller() const { return controller_; }

 private:
  static sim::node::EmulatorOptions options(std::uint64_t steps, std::int64_t spin_ns) {
    sim::node::EmulatorOptions eo;
    eo.lockstep_spin_ns = spin_ns;
    eo.mode = sim::node::EmulatorMode::kLockstep;
    eo.steps = steps;
    eo.idle_timeout_s = kIdleTimeout_s;
    return eo;
  }

  sim::Plant plant_;
  control::ControllerConfig controller_;
  sim::node::Emulator emu_;
  hal::SteadyClock clock_;
  int rc_ = -1;
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace wmr::runtime
