// Heartbeats of the cia402 profile (CiA 301 7.2.8.3.2): the times the firmware writes to the drives, the
// firmware's own heartbeat cadence, and the firmware's consumer of each drive's heartbeat. Robot code: no heap.
//   The firmware produces its heartbeat (0x704) every kCia402MasterHeartbeatEveryCycles cycles; each drive
//   consumes it with 0x1016:1 = kCia402ConsumerPeriods loop periods (a dead firmware stops the drives within
//   3 periods) and produces its own with 0x1017 = kCia402DriveHeartbeatPeriods periods, which the firmware
//   consumes with kCia402MasterTimeoutPeriods of them. CiA 301 times are ms (16 bit): rounded up, at least 1.
#pragma once

#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::drivers {

inline constexpr std::uint64_t kCia402MasterHeartbeatEveryCycles = 1;
inline constexpr double kCia402ConsumerPeriods = 3.0;        // 0x1016:1 = 3 control periods
inline constexpr double kCia402DriveHeartbeatPeriods = 5.0;  // 0x1017 = 5 control periods
inline constexpr double kCia402MasterTimeoutPeriods = 3.5;   // the firmware's consumer: 3.5 drive periods

// The CANopen times (ms, CiA 301 0x1016/0x1017) written to the drives, derived from the loop rate.
struct Cia402HeartbeatTimes {
  std::uint16_t consumer_ms = 0;  // 0x1016:1 of the drives: kCia402ConsumerPeriods periods, rounded up
  std::uint16_t producer_ms = 0;  // 0x1017 of the drives: kCia402DriveHeartbeatPeriods periods, rounded up
  double master_timeout_s = 0.0;  // the firmware's consumer of the drives' heartbeats: 3.5 producer periods
};
[[nodiscard]] Cia402HeartbeatTimes cia402_heartbeat_times(double period_s);
// The firmware's heartbeat period fits the drives' consumer: at least kCia402ConsumerPeriods heartbeats
// within 0x1016 (so that one or two late ones are no fault).
[[nodiscard]] bool cia402_master_heartbeat_fits(double master_heartbeat_period_s, const Cia402HeartbeatTimes& t);

// A drive's heartbeat / boot-up frame (0x700 + node, 1 byte: the NMT state). false: not 1 byte (rejected).
[[nodiscard]] bool cia402_heartbeat_decode(const hal::CanFrame& f, std::uint8_t& nmt_state);

// The firmware's consumer of one drive's heartbeat: the age of the last one, in cycles.
class Cia402HeartbeatConsumer {
 public:
  void on_heartbeat(std::int64_t data_k) {
    seen_ = true;
    k_ = data_k;
  }
  [[nodiscard]] bool seen() const { return seen_; }
  [[nodiscard]] std::int64_t k() const { return k_; }
  // Lost in cycle k: the last heartbeat older than limit_cycles, or none for limit_cycles since armed_k
  // (the cycle the drive became ready).
  [[nodiscard]] bool lost(std::uint64_t k, std::uint64_t armed_k, std::uint64_t limit_cycles) const;

 private:
  bool seen_ = false;
  std::int64_t k_ = 0;
};

}  // namespace wmr::drivers
