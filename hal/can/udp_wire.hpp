// The UDP multicast wire format of python-can 4.1's "udp_multicast" interface, hand-written with fixed
// buffers (no msgpack library, no heap):
//   one datagram = one msgpack map, as can/interfaces/udp_multicast/utils.py pack_message() writes it:
//   {"timestamp": float64, "arbitration_id": int, "is_extended_id": bool, "is_remote_frame": bool,
//    "is_error_frame": bool, "channel": nil|str, "dlc": int, "data": bin, "is_fd": bool,
//    "bitrate_switch": bool, "error_state_indicator": bool}
// (msgpack.packb(..., use_bin_type=True), so data is bin 8; the receiver replaces the timestamp by its own
// kernel receive time). unpack_message() passes the map to can.Message(check=True, **map).
// decode() accepts what can.Message(check=True) accepts for classic CAN: missing keys take python-can's
// defaults (is_extended_id = True!), unknown keys are skipped, data may be bin or an array of 0..255; it
// rejects CAN FD (is_fd, bitrate_switch, error_state_indicator true), DLC > 8, DLC != len(data) for data
// frames, data in remote frames, remote+error, ids out of range, truncated or trailing bytes, and nesting
// deeper than kMaxDepth. It never reads outside the buffer.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::hal::udp_wire {

inline constexpr std::size_t kMaxDatagram = 4096;  // python-can's receive max_buffer
inline constexpr std::size_t kMaxEncoded = 256;    // our datagrams are < 200 bytes
inline constexpr int kMaxDepth = 8;                // nesting of skipped unknown values

enum class WireStatus : std::uint8_t {
  kOk = 0,
  kMalformed,    // not a msgpack map of the expected shape (truncated, wrong types, trailing bytes...)
  kUnsupported,  // a valid CAN FD message: this bus is classic CAN only
  kInvalid,      // fields inconsistent (can.Message(check=True) would raise ValueError)
};

// Encodes f exactly as python-can's pack_message() (same keys, same order, same msgpack types).
// timestamp_s: the "timestamp" value (python-can receivers ignore it). Returns the byte count, 0 if f is
// not valid() or cap is too small.
[[nodiscard]] std::size_t encode(const CanFrame& f, double timestamp_s, std::uint8_t* buf, std::size_t cap);

// Decodes one datagram into out (timestamp_ns is left 0; the bus sets it). out is written only on kOk.
[[nodiscard]] WireStatus decode(const std::uint8_t* buf, std::size_t len, CanFrame& out);

}  // namespace wmr::hal::udp_wire
