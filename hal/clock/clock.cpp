#include "hal/clock/clock.hpp"

#include <cerrno>
#include <ctime>

namespace wmr::hal {

std::int64_t SteadyClock::now_ns() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerSecond + static_cast<std::int64_t>(ts.tv_nsec);
}

void SteadyClock::sleep_until(std::int64_t deadline_ns) {
  if (deadline_ns < 0) return;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerSecond);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerSecond);
  // clock_nanosleep returns the error number (not -1/errno); EINTR: a signal, sleep again (absolute, so
  // no drift).
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

void ManualClock::set_ns(std::int64_t t_ns) {
  std::int64_t cur = now_ns_.load(std::memory_order_acquire);
  while (t_ns > cur && !now_ns_.compare_exchange_weak(cur, t_ns, std::memory_order_acq_rel)) {
  }
}

void ManualClock::sleep_until(std::int64_t deadline_ns) {
  sleeps_.fetch_add(1, std::memory_order_acq_rel);
  set_ns(deadline_ns);
}

void ManualClock::advance_ns(std::int64_t dt_ns) {
  if (dt_ns > 0) now_ns_.fetch_add(dt_ns, std::memory_order_acq_rel);
}

}  // namespace wmr::hal
