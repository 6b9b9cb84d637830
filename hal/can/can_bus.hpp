// CanBus: the narrow interface every CAN backend implements (SocketCAN, UDP multicast, loopback, ...).
// Modelled on ArduPilot's AP_HAL CAN and libcanard's injected platform boundary:
//  - send() never blocks; a full queue is back-pressure (kWouldBlock), not failure;
//  - receive() waits at most the given timeout;
//  - counters only grow; the bus state is reported, never hidden.
// Implementations used by the firmware follow the firmware rules: no heap after open, no exceptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/can/can_frame.hpp"

namespace wmr::hal {

enum class SendResult : std::uint8_t {
  kOk = 0,
  kWouldBlock,  // queue full (ENOBUFS / EAGAIN): try again next cycle, counted as tx_dropped if given up
  kError,       // the frame is invalid or the bus is down / bus-off
};

enum class ReceiveResult : std::uint8_t {
  kOk = 0,    // a frame was written to the out parameter
  kTimeout,   // nothing arrived within the timeout
  kRejected,  // a datagram/frame arrived but was malformed; counted in rx_rejected, nothing written
  kError,     // the bus is down
};

enum class BusState : std::uint8_t { kActive = 0, kWarning, kPassive, kBusOff };

// Counters that only grow (never reset while the bus object lives).
struct BusCounters {
  std::uint64_t tx_ok = 0;
  std::uint64_t tx_would_block = 0;
  std::uint64_t tx_dropped = 0;  // frames the caller gave up on (see note_dropped())
  std::uint64_t tx_error = 0;
  std::uint64_t rx_ok = 0;
  std::uint64_t rx_rejected = 0;   // malformed input from the wire
  std::uint64_t error_frames = 0;  // CAN error frames seen
  std::uint64_t bus_off_events = 0;
  // Frames carrying one of this node's receive ids in the other id format (an extended 0x001 where the
  // protocol has the standard EStop 0x001: python-can's Message() defaults to is_extended_id=True). Not
  // delivered (the protocol is 11-bit only); counted so a silently ignored EStop shows in the summaries.
  std::uint64_t rx_wrong_id_format = 0;
};

class CanBus {
 public:
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  // Non-blocking send of one frame.
  [[nodiscard]] virtual SendResult send(const CanFrame& frame) = 0;

  // Non-blocking send of several frames, in order, with the same results and counters as that many send()
  // calls, in as few system calls as the backend can (UDP: sendmmsg; the default loops over send()).
  // Stops at the first frame that is not sent: returns kOk with sent == frames.size() when all went out,
  // else that frame's result (kWouldBlock / kError), frames [0, sent) sent, frame `sent` not sent and the
  // ones after it not tried (the caller decides: retry it, or give it up with note_dropped() and go on).
  [[nodiscard]] virtual SendResult send_batch(std::span<const CanFrame> frames, std::size_t& sent) {
    for (sent = 0; sent < frames.size(); ++sent) {
      const SendResult r = send(frames[sent]);
      if (r != SendResult::kOk) return r;
    }
    return SendResult::kOk;
  }

  // Wait up to timeout_ns (0 = poll) for one frame.
  [[nodiscard]] virtual ReceiveResult receive(CanFrame& out, std::int64_t timeout_ns) = 0;

  [[nodiscard]] virtual BusState state() const = 0;
  [[nodiscard]] virtual const BusCounters& counters() const = 0;

  // The caller abandoned a frame after kWouldBlock: count it as dropped.
  virtual void note_dropped() = 0;

 protected:
  // Protected and non-virtual: a bus is never deleted through a CanBus*, so no deleting destructor (and no
  // reference to operator delete) is emitted into robot code. Owners hold the concrete type (BusStorage
  // keeps it in place); host tools that own buses through a pointer use a base with a virtual destructor
  // (tools/canlog/bus_open.hpp HostBus).
  ~CanBus() = default;
};

}  // namespace wmr::hal
