#include "firmware/drivers/cia402_heartbeat.hpp"

#include <cmath>

#include "firmware/drivers/driver_profile.hpp"

namespace wmr::drivers {

namespace {
constexpr double kMsPerS = 1000.0;
constexpr double kMsEps = 1e-9;                  // periods are sums of exact decimal fractions
constexpr std::uint16_t kMaxCanopenMs = 0xFFFF;  // 0x1016/0x1017 are 16-bit ms

std::uint16_t ms_of(double s) {
  const double ms = std::ceil(s * kMsPerS - kMsEps);
  if (!(ms >= 1.0)) return 1;
  return ms > kMaxCanopenMs ? kMaxCanopenMs : static_cast<std::uint16_t>(ms);
}
}  // namespace

Cia402HeartbeatTimes cia402_heartbeat_times(double period_s) {
  Cia402HeartbeatTimes t;
  t.consumer_ms = ms_of(period_s * kCia402ConsumerPeriods);
  t.producer_ms = ms_of(period_s * kCia402DriveHeartbeatPeriods);
  t.master_timeout_s = static_cast<double>(t.producer_ms) / kMsPerS * kCia402MasterTimeoutPeriods;
  return t;
}

bool cia402_master_heartbeat_fits(double master_heartbeat_period_s, const Cia402HeartbeatTimes& t) {
  return master_heartbeat_period_s > 0.0 &&
         master_heartbeat_period_s * kCia402ConsumerPeriods <= static_cast<double>(t.consumer_ms) / kMsPerS + kMsEps;
}

bool cia402_heartbeat_decode(const hal::CanFrame& f, std::uint8_t& nmt_state) {
  if (f.extended || f.rtr || f.error || f.dlc != 1) return false;
  nmt_state = f.data[0];
  return true;
}

bool Cia402HeartbeatConsumer::lost(std::uint64_t k, std::uint64_t armed_k, std::uint64_t limit_cycles) const {
  if (!seen_) return k - armed_k > limit_cycles;
  return age_cycles(seen_, k_, k) > limit_cycles;
}

}  // namespace wmr::drivers
