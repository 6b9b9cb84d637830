#include "firmware/runtime/runtime_loop.hpp"

#include <algorithm>
#include <array>
#include <span>

#include "hal/can/spin_wait.hpp"

namespace wmr::runtime {

namespace proto = hal::protocol;

namespace {

struct Io {
  hal::CanBus& bus;
  LoopStats& stats;

  void count(hal::SendResult r) {
    if (r == hal::SendResult::kWouldBlock) {
      bus.note_dropped();  // a stale command is worse than none: never retried in a later cycle
      ++stats.tx_would_block;
    } else if (r == hal::SendResult::kError) {
      ++stats.tx_errors;
    }
  }
  void send(const hal::CanFrame& f) { count(bus.send(f)); }
  // All frames in as few system calls as the bus can (UDP: one sendmmsg); a frame not sent is given up.
  void send_all(std::span<const hal::CanFrame> frames) {
    std::size_t done = 0;
    while (done < frames.size()) {
      std::size_t sent = 0;
      const hal::SendResult r = bus.send_batch(frames.subspan(done), sent);
      done += sent;
      if (r == hal::SendResult::kOk) break;
      count(r);
      ++done;
    }
  }
};

// The profile's SYNC (native: wmr.dbc Sync, counter k mod 256; cia402: CiA 301 counter 1 + k mod 240).
void send_sync(Io& io, const FirmwareCycle& cycle, std::uint64_t k) { io.send(cycle.drivers().sync_frame(k)); }

void send_heartbeat(Io& io) {
  hal::CanFrame f;
  if (proto::encode(proto::Heartbeat{proto::NodeId::kFirmware, proto::NodeState::kOperational}, f) ==
      proto::CodecStatus::kOk) {
    io.send(f);
  }
}

void send_config_fingerprint(Io& io, const LoopOptions& o) {
  hal::CanFrame f;
  if (proto::encode(proto::ConfigFingerprint{o.config_fingerprint, o.config_rate_hz}, f) == proto::CodecStatus::kOk) {
    io.send(f);
  }
}

[[nodiscard]] std::int64_t abs64(std::int64_t v) { return v < 0 ? -v : v; }

// The fixed-size buffers of one loop (static storage: no heap, not on the stack).
struct Buffers {
  std::array<hal::CanFrame, kRxBufferFrames> rx{};
  std::array<hal::CanFrame, kMaxFramesOut> tx{};
  std::array<hal::CanFrame, drivers::kMaxShutdownFrames> off{};
  std::array<hal::CanFrame, kMaxFramesOut + 4> batch{};  // tx, heartbeat, fingerprint, challenge, next Sync
};
Buffers g_buffers;

// The receive ring of one cycle: keeps the newest kRxBufferFrames frames; older ones are overwritten and
// counted. linear() puts them in arrival order (oldest first) for the cycle.
class RxRing {
 public:
  void clear() { total_ = 0; }
  void push(const hal::CanFrame& f) {
    g_buffers.rx[total_ % kRxBufferFrames] = f;
    ++total_;
  }
  [[nodiscard]] std::size_t dropped() const { return total_ > kRxBufferFrames ? total_ - kRxBufferFrames : 0U; }
  // Rotates the buffer into arrival order; returns the frame count.
  std::size_t linear() {
    if (total_ <= kRxBufferFrames) return total_;
    std::rotate(g_buffers.rx.begin(), g_buffers.rx.begin() + static_cast<std::ptrdiff_t>(total_ % kRxBufferFrames),
                g_buffers.rx.end());
    return kRxBufferFrames;
  }
  // Counts a cycle's drops in the loop statistics and in the cycle's counters.
  std::size_t finish(LoopStats& stats, FirmwareCycle& cycle) {
    const std::size_t d = dropped();
    if (d > 0) {
      ++stats.rx_buffer_full;
      stats.rx_dropped_oldest += d;
      cycle.note_frames_dropped(d);
    }
    return linear();
  }

 private:
  std::size_t total_ = 0;
};

// Both motors off: every way out of the loop. The driver profile's shut-down frames (native: MotorCommand
// R/L, mode off, 0 V; vesc: SET_CURRENT 0 R/L; ...). k: the cycle the drivers may be waiting for.
void send_final_off(Io& io, const FirmwareCycle& cycle, std::uint64_t k) {
  const std::size_t n = cycle.drivers().shutdown(k, g_buffers.off);
  if (n == 0) ++io.stats.final_off_failed;
  for (std::size_t i = 0; i < n; ++i) {
    const hal::CanFrame& f = g_buffers.off[i];
    const hal::SendResult r = io.bus.send(f);
    if (r == hal::SendResult::kOk) {
      ++io.stats.final_off_sent;
    } else {
      ++io.stats.final_off_failed;
      if (r == hal::SendResult::kWouldBlock) io.bus.note_dropped();
    }
  }
}

// next_sync: lockstep only, the next cycle's Sync goes out in the same batch as this cycle's commands (and
// heartbeat), in the order they always had on the wire: the emulator is woken once per cycle for all of
// them instead of once for the commands and again for the Sync (UDP: one sendmmsg instead of two calls).
void finish_cycle(FirmwareCycle& cycle, Io& io, std::size_t n_rx, std::uint64_t k, const LoopOptions& options,
                  std::int64_t start_ns, std::int64_t latency_ns, hal::Clock& clock, CycleObserver observer,
                  std::int64_t rx_now_ns, bool plant_lost, const hal::CanFrame* next_sync = nullptr) {
  // Real time: the loop's timing goes out in ControllerStatus. Lockstep: zeros, so every outgoing frame is
  // a deterministic function of the inputs (a recorded lockstep run replays frame for frame).
  LoopTelemetry tel;
  if (options.mode == LoopMode::kRealtime) {
    tel.missed_cycles = io.stats.missed_cycles;
    tel.exec_time_max_ns = io.stats.exec_ns.count() > 0 ? io.stats.exec_ns.max_ns() : 0;
    tel.period_jitter_max_ns = io.stats.period_jitter_ns.count() > 0 ? io.stats.period_jitter_ns.max_ns() : 0;
  }
  tel.bus_off = io.bus.state() == hal::BusState::kBusOff;
  tel.plant_lost = plant_lost;
  cycle.set_loop_telemetry(tel);
  const std::size_t n_tx =
      cycle.process(k, std::span<const hal::CanFrame>(g_buffers.rx.data(), n_rx), g_buffers.tx, rx_now_ns);
  const bool heartbeat =
      options.send_heartbeat && k % (options.heartbeat_every_cycles > 0 ? options.heartbeat_every_cycles : 1U) == 0;
  const bool fingerprint = options.config_rate_hz != 0 && k % kConfigFingerprintEveryCycles == 0;
  if (next_sync == nullptr) {
    io.send_all(std::span<const hal::CanFrame>(g_buffers.tx.data(), n_tx));
    if (heartbeat) send_heartbeat(io);
    if (fingerprint) send_config_fingerprint(io, options);
    hal::CanFrame challenge;
    proto::ResetChallenge rc;
    if (cycle.reset_challenge(rc) && proto::encode(rc, challenge) == proto::CodecStatus::kOk) io.send(challenge);
  } else {
    // The same frames in the same order as the unbatched path, then the next Sync: one send.
    std::size_t n = 0;
    for (std::size_t i = 0; i < n_tx; ++i) g_buffers.batch[n++] = g_buffers.tx[i];
    if (heartbeat && proto::encode(proto::Heartbeat{proto::NodeId::kFirmware, proto::NodeState::kOperational},
                                   g_buffers.batch[n]) == proto::CodecStatus::kOk) {
      ++n;
    }
    if (fingerprint && proto::encode(proto::ConfigFingerprint{options.config_fingerprint, options.config_rate_hz},
                                     g_buffers.batch[n]) == proto::CodecStatus::kOk) {
      ++n;
    }
    proto::ResetChallenge rc;  // while an EStop is latched: the nonce a reset must carry
    if (cycle.reset_challenge(rc) && proto::encode(rc, g_buffers.batch[n]) == proto::CodecStatus::kOk) ++n;
    g_buffers.batch[n++] = *next_sync;
    io.send_all(std::span<const hal::CanFrame>(g_buffers.batch.data(), n));
  }
  const CycleTiming timing{clock.now_ns() - start_ns, latency_ns};
  io.stats.exec_ns.add(timing.exec_ns);
  ++io.stats.cycles_run;
  if (observer.fn != nullptr) observer.fn(observer.ctx, cycle.last(), cycle, timing);
}

LoopResult run_realtime(FirmwareCycle& cycle, Io& io, hal::Clock& clock, const LoopOptions& options,
                        const volatile std::sig_atomic_t* stop, CycleObserver observer, std::uint64_t& k_out) {
  const std::int64_t period = options.period_ns;
  std::int64_t deadline = clock.now_ns() + period;
  std::int64_t prev_wake = 0;
  std::int64_t prev_deadline = 0;
  bool have_prev = false;
  std::uint64_t k = 0;
  RxRing ring;
  while (options.cycles == 0 || k < options.cycles) {
    k_out = k;
    if (stop != nullptr && *stop != 0) return LoopResult::kStopped;
    clock.sleep_until(deadline);
    const std::int64_t wake = clock.now_ns();
    const std::int64_t latency = wake - deadline;
    io.stats.wake_latency_ns.add(latency);
    // Period jitter: the actual wake-to-wake interval against the scheduled one (a period, or several
    // after skipped cycles).
    if (have_prev) io.stats.period_jitter_ns.add(abs64((wake - prev_wake) - (deadline - prev_deadline)));
    prev_wake = wake;
    prev_deadline = deadline;
    have_prev = true;

    if (options.send_sync) send_sync(io, cycle, k);
    // Drain everything that is there (bounded), keeping the newest frames.
    ring.clear();
    std::size_t receives = 0;
    hal::CanFrame f;
    for (; receives < kMaxDrainFrames; ++receives) {
      const hal::ReceiveResult r = io.bus.receive(f, 0);
      if (r == hal::ReceiveResult::kOk) {
        ring.push(f);
      } else if (r == hal::ReceiveResult::kRejected) {
        continue;  // counted by the bus
      } else {
        if (r == hal::ReceiveResult::kError) ++io.stats.rx_errors;
        break;
      }
    }
    if (receives == kMaxDrainFrames) ++io.stats.rx_drain_limit;
    const std::int64_t rx_now = options.rx_clock != nullptr ? options.rx_clock->now_ns() : 0;
    const std::size_t n = ring.finish(io.stats, cycle);
    finish_cycle(cycle, io, n, k, options, wake, latency, clock, observer, rx_now, false);

    ++k;
    k_out = k;
    deadline += period;
    const std::int64_t now = clock.now_ns();
    if (now > deadline) {
      // Overrun: skip every deadline already passed and count them.
      const std::int64_t skipped = (now - deadline) / period + 1;
      deadline += skipped * period;
      k += static_cast<std::uint64_t>(skipped);
      io.stats.missed_cycles += static_cast<std::uint64_t>(skipped);
    }
  }
  return LoopResult::kDone;
}

// Lockstep, at the deadline: takes what the bus already holds (no wait) until the answer of cycle k is
// complete, at most kMaxDrainFrames frames. False on a bus error (counted).
[[nodiscard]] bool drain_queued_answer(Io& io, const FirmwareCycle& cycle, RxRing& ring, std::uint64_t k,
                                       unsigned complete, unsigned& seen) {
  hal::CanFrame f;
  for (std::size_t i = 0; i < kMaxDrainFrames && seen != complete; ++i) {
    const hal::ReceiveResult r = io.bus.receive(f, 0);
    if (r == hal::ReceiveResult::kOk) {
      seen |= cycle.drivers().answer_bits(f, k);
      ring.push(f);
    } else if (r == hal::ReceiveResult::kError) {
      ++io.stats.rx_errors;
      return false;
    } else if (r != hal::ReceiveResult::kRejected) {
      break;  // nothing more queued
    }
  }
  return true;
}

LoopResult run_lockstep(FirmwareCycle& cycle, Io& io, hal::Clock& clock, const LoopOptions& options,
                        const volatile std::sig_atomic_t* stop, CycleObserver observer, std::uint64_t& k_out) {
  RxRing ring;
  std::uint64_t timeouts_in_row = 0;
  bool sync_sent = false;  // Sync(k) already sent in the batch of cycle k - 1
  for (std::uint64_t k = 0; options.cycles == 0 || k < options.cycles; ++k) {
    k_out = k;
    if (stop != nullptr && *stop != 0) return LoopResult::kStopped;
    const std::int64_t start = clock.now_ns();
    if (!sync_sent) send_sync(io, cycle, k);  // else it went out with the previous cycle's commands
    std::int64_t last_sync = start;
    const std::int64_t give_up = start + (k == 0 ? options.startup_timeout_ns : options.lockstep_timeout_ns);
    unsigned seen = 0;
    const unsigned complete = cycle.drivers().answer_mask();  // the profile says when the answer is complete
    bool timed_out = false;
    ring.clear();
    hal::CanFrame f;
    while (seen != complete) {
      const std::int64_t now = clock.now_ns();
      if (now >= give_up) {
        // Past the deadline, what is already queued still counts: a firmware stopped or descheduled past
        // it finds the answer waiting (the plant answered; the frames' age is their counter, not when we
        // happened to read them). Bounded by kMaxDrainFrames reads: a flood cannot hide a lost plant.
        if (!drain_queued_answer(io, cycle, ring, k, complete, seen)) return LoopResult::kBusError;
        if (seen == complete) break;
        if (k == 0) return LoopResult::kStartupTimeout;
        timed_out = true;
        break;
      }
      if (k == 0 && seen == 0U && now - last_sync >= options.startup_retry_ns) {
        send_sync(io, cycle, 0);  // the emulator may not have been listening yet
        last_sync = now;
      }
      if (stop != nullptr && *stop != 0) return LoopResult::kStopped;
      std::int64_t wait = give_up - now;
      if (k == 0 && wait > options.startup_retry_ns) wait = options.startup_retry_ns;
      const hal::ReceiveResult r = hal::receive_spin_then_wait(io.bus, clock, f, wait, options.lockstep_spin_ns);
      if (r == hal::ReceiveResult::kOk) {
        seen |= cycle.drivers().answer_bits(f, k);
        ring.push(f);
      } else if (r == hal::ReceiveResult::kError) {
        ++io.stats.rx_errors;
        return LoopResult::kBusError;
      }
    }
    if (timed_out) {
      ++io.stats.lockstep_timeouts;
      ++timeouts_in_row;
      if (timeouts_in_row > io.stats.lockstep_timeouts_max_run) io.stats.lockstep_timeouts_max_run = timeouts_in_row;
    } else {
      timeouts_in_row = 0;
    }
    const std::size_t n = ring.finish(io.stats, cycle);
    const bool give_up_plant =
        timed_out && options.max_lockstep_timeouts > 0 && timeouts_in_row >= options.max_lockstep_timeouts;
    // Sync(k+1) rides with this cycle's commands when there is a next cycle (not the last, no stop, no
    // plant-lost exit): the same frames in the same order, one send.
    // The profile's SYNC is a function of k alone (native: k mod 256; cia402: the CiA 301 counter).
    const hal::CanFrame next_sync = cycle.drivers().sync_frame(k + 1);
    sync_sent = !give_up_plant && (options.cycles == 0 || k + 1 < options.cycles) && (stop == nullptr || *stop == 0);
    // rx_now 0: in lockstep the ages come from the counters (deterministic), never from the wall clock.
    finish_cycle(cycle, io, n, k, options, clock.now_ns(), 0, clock, observer, 0, timed_out,
                 sync_sent ? &next_sync : nullptr);
    if (give_up_plant) {
      k_out = k + 1;
      return LoopResult::kPlantLost;
    }
    k_out = k + 1;
  }
  return LoopResult::kDone;
}

}  // namespace

LoopResult run_loop(FirmwareCycle& cycle, hal::CanBus& bus, hal::Clock& clock, const LoopOptions& options,
                    LoopStats& stats, const volatile std::sig_atomic_t* stop, CycleObserver observer) {
  Io io{bus, stats};
  const std::int64_t t0 = clock.now_ns();
  std::uint64_t k = 0;
  const LoopResult r = options.mode == LoopMode::kLockstep ? run_lockstep(cycle, io, clock, options, stop, observer, k)
                                                           : run_realtime(cycle, io, clock, options, stop, observer, k);
  stats.last_k = k;
  // Every way out: the drivers are commanded off (mode off, 0 V), whatever the reason; a refused send is
  // counted (a bus in error may still take it, so it is always tried).
  send_final_off(io, cycle, k);
  stats.wall_ns = clock.now_ns() - t0;
  return r;
}

}  // namespace wmr::runtime
