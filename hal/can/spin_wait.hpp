// Lockstep waits with a bounded busy-poll: receive_spin_then_wait() polls the bus
// (receive(out, 0): the UDP bus's non-blocking recvmmsg) for up to spin_ns before it falls back to the
// blocking receive() with the rest of the timeout.
//
// Why: in lockstep the two processes hand the turn back and forth every cycle. A process that blocks in
// the kernel must be woken by its partner's send (a wake-up, and on an idle core often a halted vCPU to
// restart: tens of microseconds here); a process that is still polling when the answer arrives takes it
// with no wake-up at all. The partner's half of a cycle takes ~10-30 us, so a spin of ~100 us covers it
// and only a lost or slow partner falls through to the blocking wait.
//
// Bounded so that a spinner never starves its partner on a loaded machine: at most spin_ns of polling per
// call (by the caller's clock, the same time base as the timeout), at most spin_ns / kSpinPollMin_ns + 1
// polls (so a clock that does not move, ManualClock, ends the spin too), and sched_yield() after every
// empty poll: a partner waiting for this core is scheduled at once (without one, the yield returns at once).
// Results are those of receive(): the spin only changes when a frame is read, never which frames or in
// what order, so lockstep runs stay bit-for-bit identical with any spin (0 = no poll, the blocking wait
// only). Real-time loops never call this: they never wait for a partner.
// No heap, no exceptions (firmware rules).
#pragma once

#include <sched.h>

#include <cstdint>

#include "hal/can/can_bus.hpp"
#include "hal/clock/clock.hpp"

namespace wmr::hal {

inline constexpr std::int64_t kSpinPollMin_ns = 250;             // one poll (system call + yield) takes longer
inline constexpr std::int64_t kMaxLockstepSpin_ns = 10'000'000;  // 10 ms: the largest spin a program accepts
// The programs' default spin (wmr-firmware, wmr-emulator, wmr-bus-pingpong --lockstep-spin-us / --spin-us):
// covers the partner's half of a cycle here (bench/hil_ratio.py).
inline constexpr long long kLockstepSpinDefault_us = 100;

// Waits up to timeout_ns for one frame: polls for up to spin_ns (0: no polling), then blocks for what is
// left of timeout_ns. kRejected / kError end the wait at once, as from receive().
[[nodiscard]] inline ReceiveResult receive_spin_then_wait(CanBus& bus, const Clock& clock, CanFrame& out,
                                                          std::int64_t timeout_ns, std::int64_t spin_ns) {
  if (spin_ns <= 0 || timeout_ns <= 0) return bus.receive(out, timeout_ns);
  const std::int64_t start = clock.now_ns();
  const std::int64_t spin = spin_ns < timeout_ns ? spin_ns : timeout_ns;
  const std::int64_t max_polls = spin / kSpinPollMin_ns + 1;
  std::int64_t now = start;
  for (std::int64_t polls = 0; polls < max_polls && now - start < spin; ++polls) {
    const ReceiveResult r = bus.receive(out, 0);
    if (r != ReceiveResult::kTimeout) return r;
    (void)sched_yield();
    now = clock.now_ns();
  }
  const std::int64_t left = timeout_ns - (now - start);
  return bus.receive(out, left > 0 ? left : 0);
}

}  // namespace wmr::hal
