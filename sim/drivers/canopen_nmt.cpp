#include "sim/drivers/canopen_nmt.hpp"

namespace wmr::sim::drivers {

namespace co = hal::canopen;

namespace {
constexpr double kTimeEps_s = 1e-9;  // emulator times are sums of periods
constexpr double kMsPerS = 1000.0;
}  // namespace

void NmtSlave::boot(double t_s, std::vector<hal::CanFrame>& out) {
  hal::CanFrame f = co::std_frame(co::kCobHeartbeatBase + node_, 1);
  f.data[0] = static_cast<std::uint8_t>(co::NmtState::kBootUp);
  out.push_back(f);
  state_ = co::NmtState::kPreOperational;
  next_heartbeat_s_ = t_s;  // the first heartbeat once the producer time is set
  consumer_armed_ = false;
}

NmtEvent NmtSlave::on_nmt(const hal::CanFrame& f) {
  if (f.extended || f.rtr || f.id != co::kCobNmt || f.dlc != 2) return NmtEvent::kNone;
  if (f.data[1] != 0 && f.data[1] != node_) return NmtEvent::kNone;
  const co::NmtState before = state_;
  switch (static_cast<co::NmtCommand>(f.data[0])) {
    case co::NmtCommand::kStart:
      state_ = co::NmtState::kOperational;
      break;
    case co::NmtCommand::kStop:
      state_ = co::NmtState::kStopped;
      break;
    case co::NmtCommand::kEnterPreOperational:
      state_ = co::NmtState::kPreOperational;
      break;
    case co::NmtCommand::kResetNode:
      return NmtEvent::kResetNode;
    case co::NmtCommand::kResetCommunication:
      return NmtEvent::kResetCommunication;
    default:
      return NmtEvent::kNone;
  }
  return state_ != before ? NmtEvent::kStateChanged : NmtEvent::kNone;
}

void NmtSlave::produce(double t_s, std::uint16_t period_ms, std::vector<hal::CanFrame>& out) {
  if (period_ms == 0 || producer_stopped_ || state_ == co::NmtState::kBootUp) {
    next_heartbeat_s_ = t_s;
    return;
  }
  if (t_s + kTimeEps_s < next_heartbeat_s_) return;
  hal::CanFrame f = co::std_frame(co::kCobHeartbeatBase + node_, 1);
  f.data[0] = static_cast<std::uint8_t>(state_);
  out.push_back(f);
  next_heartbeat_s_ = t_s + static_cast<double>(period_ms) / kMsPerS;
}

void NmtSlave::on_heartbeat(const hal::CanFrame& f, double t_s, std::uint8_t watch_node) {
  if (watch_node == 0 || f.extended || f.rtr || f.dlc != 1 || f.id != co::kCobHeartbeatBase + watch_node) return;
  consumer_armed_ = true;
  consumer_last_s_ = t_s;
}

bool NmtSlave::consumer_expired(double t_s, std::uint16_t timeout_ms) {
  if (timeout_ms == 0 || !consumer_armed_) return false;
  if (t_s - consumer_last_s_ <= static_cast<double>(timeout_ms) / kMsPerS + kTimeEps_s) return false;
  consumer_armed_ = false;  // one event; the next heartbeat re-arms
  return true;
}

}  // namespace wmr::sim::drivers
