// The loop around FirmwareCycle: real time (50 Hz on a monotonic clock, absolute deadlines, overrun
// policy "skip and count") or lockstep (Sync(k) -> wait for the emulator's measurements of step k ->
// cycle -> commands; no sleeping). No heap: the receive buffer and the statistics are fixed-size.
//
// Real time, cycle k:  sleep_until(deadline_k) -> send Sync(k) -> drain the bus COMPLETELY (non-blocking,
//   at most kMaxDrainFrames receives) into a ring that keeps the newest kRxBufferFrames frames (the older
//   ones are dropped and counted: a backlog never carries over into the next cycle) -> cycle.process(k,
//   frames, rx_now) -> send its frames (+ Heartbeat every kHeartbeatEveryCycles) -> deadline += period;
//   if the cycle ran past one or more further deadlines they are skipped (k advances by the number
//   skipped, counted in missed_cycles), never run late back-to-back. rx_now is options.rx_clock's time
//   after the drain (the clock of the frames' receive timestamps: CLOCK_REALTIME for SocketCAN and UDP),
//   so the cycle judges each frame by its age.
// Lockstep, cycle k: send Sync(k) -> receive (same ring) until both MotorStatus frames with counter
//   k mod 256 arrived (the driver profile decides: answer_bits/answer_mask) or lockstep_timeout_ns passed -> process -> send.
//   A timeout is "plant lost" for that cycle (a supervisor fault: the commands go out mode-off); after
//   max_lockstep_timeouts timeouts in a row the loop gives up (LoopResult::kPlantLost). Ages come from
//   the counters (the emulator's are k mod 256), never from the wall clock, so lockstep stays deterministic.
//   At the deadline the loop first takes what is already queued (at most kMaxDrainFrames frames, no wait):
//   a firmware stopped or descheduled past its deadline finds the answer waiting and that is no timeout.
//   Cycle 0 repeats Sync(0) every startup_retry_ns until the emulator answers (up to startup_timeout_ns),
//   so the start order of the two processes does not matter.
// Every way out of run_loop (end of cycles, stop flag, startup timeout, bus error, plant lost) sends a
// the driver profile's shut-down frames (native: MotorCommand pair, mode off, 0 V) to both drivers (LoopStats::final_off_*: a failed send is
// counted, never retried forever).
#pragma once

#include <csignal>
#include <cstdint>

#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/timing_stats.hpp"
#include "hal/can/can_bus.hpp"
#include "hal/clock/clock.hpp"

namespace wmr::runtime {

enum class LoopMode : std::uint8_t { kRealtime = 0, kLockstep = 1 };

inline constexpr std::size_t kRxBufferFrames = 128;        // newest frames handed to one cycle
inline constexpr std::size_t kMaxDrainFrames = 4096;       // receives per real-time cycle at most (bounded time)
inline constexpr std::uint64_t kHeartbeatEveryCycles = 5;  // 100 ms at 50 Hz
inline constexpr std::uint64_t kConfigFingerprintEveryCycles = 250;  // ConfigFingerprint telemetry: 5 s at 50 Hz

struct LoopOptions {
  LoopMode mode = LoopMode::kRealtime;
  std::uint64_t cycles = 0;             // 0 = until stop is set
  std::int64_t period_ns = 20'000'000;  // 50 Hz
  // Lockstep: the plant's time stands still while the firmware waits (the emulator integrates a step only
  // when both commands arrived), so a long timeout moves nothing; a timed-out cycle is a plant_lost
  // fault (mode-off commands go out at once) and max_lockstep_timeouts in a row end the run.
  std::int64_t lockstep_timeout_ns = 1'000'000'000;
  std::uint64_t max_lockstep_timeouts = 3;  // consecutive; 0 = never give up
  // Lockstep: poll the bus for up to this long before each blocking wait for the plant's answer
  // (hal/can/spin_wait.hpp: no wake-up when the answer comes within it; bounded, yields the core).
  // 0 = block at once. Never used in real time. It changes when frames are read, never which: results
  // are identical with any value.
  std::int64_t lockstep_spin_ns = 0;
  std::int64_t startup_retry_ns = 200'000'000;
  std::int64_t startup_timeout_ns = 30'000'000'000;
  bool send_sync = true;
  bool send_heartbeat = true;
  // The firmware's Heartbeat goes out in every cycle k with k % heartbeat_every_cycles == 0 (>= 1; the cia402
  // profile: every cycle, the drives' heartbeat consumer trips 3 periods after the firmware died).
  std::uint64_t heartbeat_every_cycles = kHeartbeatEveryCycles;
  // Real time: the clock of the frames' receive timestamps (nullptr: none, ages by the cycle of arrival).
  const hal::Clock* rx_clock = nullptr;
  // ConfigFingerprint telemetry (0x382) after cycle 0 and every kConfigFingerprintEveryCycles cycles, when
  // config_rate_hz != 0 (wmr-firmware sets both from firmware/config; in-process tests leave it off).
  std::uint32_t config_fingerprint = 0;
  std::uint16_t config_rate_hz = 0;
};

struct LoopStats {
  std::uint64_t cycles_run = 0;                 // cycles executed
  std::uint64_t missed_cycles = 0;              // deadlines skipped (real time)
  std::uint64_t lockstep_timeouts = 0;          // lockstep cycles that ran without a complete answer
  std::uint64_t lockstep_timeouts_max_run = 0;  // longest run of consecutive lockstep timeouts
  std::uint64_t rx_buffer_full = 0;     // cycles that received more than kRxBufferFrames frames (oldest dropped)
  std::uint64_t rx_dropped_oldest = 0;  // frames dropped that way (oldest first)
  std::uint64_t rx_drain_limit = 0;     // real-time cycles that stopped draining at kMaxDrainFrames
  std::uint64_t tx_would_block = 0;     // frames given up after back-pressure
  std::uint64_t tx_errors = 0;
  std::uint64_t rx_errors = 0;
  LoopHistogram exec_ns{};             // wake (or start of cycle) -> frames sent
  LoopHistogram period_jitter_ns{};    // |(wake_k - wake_{k-1}) - (deadline_k - deadline_{k-1})| (real time)
  LoopHistogram wake_latency_ns{};     // wake_k - deadline_k (real time)
  std::int64_t wall_ns = 0;            // loop duration
  std::uint64_t last_k = 0;            // the cycle index the loop stopped at (next cycle, or the one cut short)
  std::uint32_t final_off_sent = 0;    // final mode-off MotorCommands accepted by the bus (2 = both)
  std::uint32_t final_off_failed = 0;  // final mode-off MotorCommands the bus refused
};

// The timing of one cycle, handed to the observer.
struct CycleTiming {
  std::int64_t exec_ns = 0;          // start of the cycle -> frames sent
  std::int64_t wake_latency_ns = 0;  // real time: wake - deadline (0 in lockstep)
};

// Called after every cycle (outside the timed part), e.g. the host-side CSV log. A plain function
// pointer and a context: no std::function in firmware code.
struct CycleObserver {
  void (*fn)(void* ctx, const CycleRecord& rec, const FirmwareCycle& cycle, const CycleTiming& timing) = nullptr;
  void* ctx = nullptr;
};

enum class LoopResult : std::uint8_t { kDone = 0, kStopped, kStartupTimeout, kBusError, kPlantLost };

[[nodiscard]] constexpr const char* to_string(LoopResult r) {
  switch (r) {
    case LoopResult::kDone:
      return "done";
    case LoopResult::kStopped:
      return "stopped";
    case LoopResult::kStartupTimeout:
      return "startup_timeout";
    case LoopResult::kBusError:
      return "bus_error";
    case LoopResult::kPlantLost:
      return "plant_lost";
  }
  return "unknown";
}

// Runs until options.cycles cycles ran or *stop becomes non-zero (e.g. from a signal handler), or a
// startup timeout, bus error or lost plant; then sends the final mode-off commands (see above).
[[nodiscard]] LoopResult run_loop(FirmwareCycle& cycle, hal::CanBus& bus, hal::Clock& clock, const LoopOptions& options,
                                  LoopStats& stats, const volatile std::sig_atomic_t* stop, CycleObserver observer);

}  // namespace wmr::runtime
