// NMT slave state machine, heartbeat producer and heartbeat consumer of an emulated CANopen device
// (CiA 301 7.2.8). Time is an input (t_s: the emulator's clock, t_k = k period in lockstep), so lockstep
// runs are deterministic. Host-only.
//
//   power on / reset    -> boot-up message 0x700+n (0x00), state pre-operational
//   NMT 0x01 start      -> operational;  0x02 stop -> stopped;  0x80 -> pre-operational
//   NMT 0x81 reset node / 0x82 reset communication -> the owner resets its objects, then boot-up again
//   heartbeat producer  every 0x1017 ms (0 = off): 0x700+n, 1 byte = the NMT state
//   heartbeat consumer  0x1016 sub 1 = node << 16 | time_ms: armed by the first heartbeat of that node; no
//                       heartbeat for time_ms -> a heartbeat event (once, until the next heartbeat re-arms)
#pragma once

#include <cstdint>
#include <vector>

#include "hal/can/can_frame.hpp"
#include "hal/protocol/canopen.hpp"

namespace wmr::sim::drivers {

enum class NmtEvent : std::uint8_t { kNone, kStateChanged, kResetNode, kResetCommunication };

class NmtSlave {
 public:
  explicit NmtSlave(std::uint8_t node_id) : node_(node_id) {}

  // Boot-up (power on, or after a reset): state pre-operational, the boot-up frame appended to out.
  void boot(double t_s, std::vector<hal::CanFrame>& out);
  // An NMT command frame (id 0x000) for this node (or all: node 0). Returns what the owner must do.
  NmtEvent on_nmt(const hal::CanFrame& f);
  [[nodiscard]] hal::canopen::NmtState state() const { return state_; }
  [[nodiscard]] std::uint8_t node_id() const { return node_; }

  // Producer: appends a heartbeat to out when one is due at t_s (period_ms from 0x1017; 0 = off).
  void produce(double t_s, std::uint16_t period_ms, std::vector<hal::CanFrame>& out);
  // Consumer: a frame on 0x700+m; watch_node/timeout_ms from 0x1016 sub 1.
  void on_heartbeat(const hal::CanFrame& f, double t_s, std::uint8_t watch_node);
  // True once when the watched heartbeat has been missing for more than timeout_ms (0 = off).
  [[nodiscard]] bool consumer_expired(double t_s, std::uint16_t timeout_ms);
  void set_producer_stopped(bool stopped) { producer_stopped_ = stopped; }

 private:
  std::uint8_t node_;
  hal::canopen::NmtState state_ = hal::canopen::NmtState::kBootUp;
  double next_heartbeat_s_ = 0.0;
  bool producer_stopped_ = false;
  bool consumer_armed_ = false;
  double consumer_last_s_ = 0.0;
};

}  // namespace wmr::sim::drivers
