// LoopbackBus: an in-process CAN bus for tests and in-process simulation.
// A LoopbackHub is the wire: every LoopbackBus attached to it receives the frames the OTHER endpoints send
// (never its own, like a CAN controller without self-reception). Each endpoint has a fixed-capacity ring
// (kLoopbackQueueCapacity frames); send() to a full ring is back-pressure (kWouldBlock) and delivers to
// nobody (all-or-nothing). Thread-safe (one mutex per hub), no heap: the hub holds all rings in place.
#pragma once

#include <pthread.h>
#include <time.h>

#include <array>
#include <cerrno>
#include <cstddef>
#include <cstdint>

#include "hal/can/can_bus.hpp"
#include "hal/can/open_status.hpp"

namespace wmr::hal {

inline constexpr std::size_t kLoopbackQueueCapacity = 256;  // frames per endpoint
inline constexpr std::size_t kLoopbackMaxEndpoints = 8;

class LoopbackBus;

// The hub's lock and wake-up on pthreads directly: std::mutex::lock() and std::unique_lock may throw
// std::system_error (they reference libstdc++'s __throw_system_error), which robot code may not
// (firmware_no_heap_no_exceptions). Same semantics: a plain mutex, waits on CLOCK_MONOTONIC.
class HubMutex {
 public:
  HubMutex() = default;
  HubMutex(const HubMutex&) = delete;
  HubMutex& operator=(const HubMutex&) = delete;
  ~HubMutex() { (void)pthread_mutex_destroy(&m_); }
  void lock() { (void)pthread_mutex_lock(&m_); }  // BasicLockable: std::lock_guard<HubMutex>
  void unlock() { (void)pthread_mutex_unlock(&m_); }
  pthread_mutex_t m_ = PTHREAD_MUTEX_INITIALIZER;
};

class HubCondition {
 public:
  HubCondition() = default;
  HubCondition(const HubCondition&) = delete;
  HubCondition& operator=(const HubCondition&) = delete;
  ~HubCondition() { (void)pthread_cond_destroy(&c_); }
  void notify_all() { (void)pthread_cond_broadcast(&c_); }
  // With m held: waits until pred() or timeout_ns (CLOCK_MONOTONIC) have passed; spurious wake-ups re-check.
  template <class Pred>
  void wait_for(HubMutex& m, std::int64_t timeout_ns, Pred pred) {
    constexpr std::int64_t kNsPerS = 1000000000;
    timespec deadline{};
    (void)clock_gettime(CLOCK_MONOTONIC, &deadline);
    const std::int64_t ns = static_cast<std::int64_t>(deadline.tv_nsec) + timeout_ns % kNsPerS;
    deadline.tv_sec += static_cast<time_t>(timeout_ns / kNsPerS + ns / kNsPerS);
    deadline.tv_nsec = static_cast<long>(ns % kNsPerS);
    while (!pred()) {
      if (pthread_cond_clockwait(&c_, &m.m_, CLOCK_MONOTONIC, &deadline) == ETIMEDOUT) return;
    }
  }

 private:
  pthread_cond_t c_ = PTHREAD_COND_INITIALIZER;
};

class LoopbackHub {
 public:
  LoopbackHub() = default;
  LoopbackHub(const LoopbackHub&) = delete;
  LoopbackHub& operator=(const LoopbackHub&) = delete;
  ~LoopbackHub() = default;  // endpoints must be destroyed (or closed) first

  [[nodiscard]] std::size_t attached() const;

  // A process-wide hub (48 KiB, in loopback_default_hub.cpp: linked only into programs that call this),
  // e.g. for open_bus("loopback") with BusOptions::hub = &LoopbackHub::default_hub().
  static LoopbackHub& default_hub();

 private:
  friend class LoopbackBus;
  struct Ring {
    std::array<CanFrame, kLoopbackQueueCapacity> frames{};
    std::size_t head = 0;  // oldest frame
    std::size_t count = 0;
    bool attached = false;
  };
  mutable HubMutex mutex_;
  HubCondition arrived_;
  std::array<Ring, kLoopbackMaxEndpoints> rings_{};
};

class LoopbackBus final : public CanBus {
 public:
  LoopbackBus() = default;
  explicit LoopbackBus(LoopbackHub& hub) { (void)open(hub); }
  ~LoopbackBus() { close(); }  // not virtual: CanBus is never deleted through a base pointer

  // Attach to hub (kHubFull if all kLoopbackMaxEndpoints slots are taken, kAlreadyOpen if attached).
  [[nodiscard]] OpenStatus open(LoopbackHub& hub);
  void close();
  [[nodiscard]] bool is_open() const { return hub_ != nullptr; }

  // Invalid frames (CanFrame::valid() false), a closed endpoint or an injected bus-off: kError.
  [[nodiscard]] SendResult send(const CanFrame& frame) override;
  [[nodiscard]] ReceiveResult receive(CanFrame& out, std::int64_t timeout_ns) override;
  [[nodiscard]] BusState state() const override { return state_; }
  [[nodiscard]] const BusCounters& counters() const override { return counters_; }
  void note_dropped() override { ++counters_.tx_dropped; }

  // Fault injection for tests: pretend the controller went to this state (kBusOff also counts a bus-off
  // event and makes send() fail until the state is set back).
  void inject_state(BusState s);
  // Frames waiting in this endpoint's ring.
  [[nodiscard]] std::size_t pending() const;

 private:
  LoopbackHub* hub_ = nullptr;
  std::size_t slot_ = 0;
  BusState state_ = BusState::kActive;
  BusCounters counters_{};
};

}  // namespace wmr::hal
