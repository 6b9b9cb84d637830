// The SDO client of the cia402 profile (CiA 301 7.2.4, expedited transfers only): the configuration table the
// master writes to each drive, and the check of one response against the request it answers. Pure functions,
// no state: the profile keeps which step is outstanding and what a value means. Robot code: no heap.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::drivers {

struct Cia402SdoStep {
  bool upload = false;
  bool check = false;  // upload: the value read must equal `value`
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;
  std::uint8_t size = 0;  // download: 1, 2 or 4 bytes
};

inline constexpr std::size_t kCia402SdoSteps = 30;
using Cia402Configuration = std::array<Cia402SdoStep, kCia402SdoSteps>;

// What the configuration writes (from Cia402Params and the heartbeat times derived from the rate).
struct Cia402ConfigValues {
  std::uint8_t sync_counter_overflow = 0;    // 0x1019
  std::uint8_t master_node_id = 0;           // 0x1016:1 node
  std::uint16_t consumer_heartbeat_ms = 0;   // 0x1016:1 time
  std::uint16_t producer_heartbeat_ms = 0;   // 0x1017
  std::uint16_t max_torque_permille = 0;     // 0x6072
  std::int16_t abort_connection_option = 0;  // 0x6007
};

// The steps, in order, for the drive at node n: 0x1019 written and read back; 0x1000 and 0x6076 uploaded;
// RPDO2-4 and TPDO2-4 disabled (COB-id bit 31); 0x6060 = 10; RPDO1 and TPDO1 remapped (CiA 301 7.5.2.36:
// disable, count 0, entries, count, transmission type, enable); 0x6072, 0x1017, 0x1016:1, 0x6007.
[[nodiscard]] Cia402Configuration cia402_configuration(const Cia402ConfigValues& v, std::uint8_t node);

enum class Cia402SdoOutcome : std::uint8_t {
  kRejected,  // not a response to this request (another object, wrong command specifier, length): counted
  kDone,      // download confirmed, or upload answered (value: the data, masked to the size indicated)
  kAborted,   // the server aborted (value: the abort code)
  kMismatch,  // an upload with `check`: the value read differs (value: what was read)
};
struct Cia402SdoResponse {
  Cia402SdoOutcome outcome = Cia402SdoOutcome::kRejected;
  std::uint32_t value = 0;
};
// The response f (from 0x580 + n, already matched to the node) to the outstanding step s.
[[nodiscard]] Cia402SdoResponse cia402_sdo_response(const Cia402SdoStep& s, const hal::CanFrame& f);

}  // namespace wmr::drivers
