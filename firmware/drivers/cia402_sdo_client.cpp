#include "firmware/drivers/cia402_sdo_client.hpp"

#include "hal/protocol/canopen.hpp"

namespace wmr::drivers {

namespace co = hal::canopen;

namespace {
constexpr std::uint8_t kSdoBytes = 8;                  // every SDO frame (CiA 301 7.2.4.3)
constexpr std::uint8_t kUploadResponseMask = 0xF3U;    // scs, e, s (n masked out)
constexpr std::uint8_t kUploadExpeditedSized = 0x43U;  // scs 2, e = 1, s = 1
}  // namespace

Cia402Configuration cia402_configuration(const Cia402ConfigValues& v, std::uint8_t n) {
  const std::uint32_t rpdo_id = co::kCobRpdo1Base + n;
  const std::uint32_t tpdo_id = co::kCobTpdo1Base + n;
  const std::uint32_t consumer = (static_cast<std::uint32_t>(v.master_node_id) << 16U) | v.consumer_heartbeat_ms;
  auto off = [](std::uint32_t cob) { return co::kPdoCobIdInvalid | cob; };
  return {{
      // SYNC with a counter: the drive must expect one (a stock drive's 0x1019 is 0), read back.
      {false, false, co::kObjSyncCounterOverflow, 0, v.sync_counter_overflow, 1},
      {true, true, co::kObjSyncCounterOverflow, 0, v.sync_counter_overflow, 1},
      {true, false, co::kObjDeviceType, 0, 0, 4},
      {true, false, co::kObjRatedTorque, 0, 0, 4},
      // Every PDO not used disabled (COB-id bit 31): a stock drive ships RPDO2-4 / TPDO2-4 enabled.
      {false, false, static_cast<std::uint16_t>(co::kObjRpdo1Comm + 1), 1, off(co::rpdo_cob(1, n)), 4},
      {false, false, static_cast<std::uint16_t>(co::kObjRpdo1Comm + 2), 1, off(co::rpdo_cob(2, n)), 4},
      {false, false, static_cast<std::uint16_t>(co::kObjRpdo1Comm + 3), 1, off(co::rpdo_cob(3, n)), 4},
      {false, false, static_cast<std::uint16_t>(co::kObjTpdo1Comm + 1), 1, off(co::tpdo_cob(1, n)), 4},
      {false, false, static_cast<std::uint16_t>(co::kObjTpdo1Comm + 2), 1, off(co::tpdo_cob(2, n)), 4},
      {false, false, static_cast<std::uint16_t>(co::kObjTpdo1Comm + 3), 1, off(co::tpdo_cob(3, n)), 4},
      {false, false, co::kObjModesOfOperation, 0, static_cast<std::uint8_t>(co::kModeCyclicSyncTorque), 1},
      // RPDO1: disable, clear, map controlword + target torque, count, synchronous, enable (CiA 301 7.5.2.36).
      {false, false, co::kObjRpdo1Comm, 1, co::kPdoCobIdInvalid | rpdo_id, 4},
      {false, false, co::kObjRpdo1Map, 0, 0, 1},
      {false, false, co::kObjRpdo1Map, 1, co::map_entry(co::kObjControlword, 0, 16), 4},
      {false, false, co::kObjRpdo1Map, 2, co::map_entry(co::kObjTargetTorque, 0, 16), 4},
      {false, false, co::kObjRpdo1Map, 0, 2, 1},
      {false, false, co::kObjRpdo1Comm, 2, co::kTransmissionSync1, 1},
      {false, false, co::kObjRpdo1Comm, 1, rpdo_id, 4},
      // TPDO1: statusword + torque actual + position actual.
      {false, false, co::kObjTpdo1Comm, 1, co::kPdoCobIdInvalid | tpdo_id, 4},
      {false, false, co::kObjTpdo1Map, 0, 0, 1},
      {false, false, co::kObjTpdo1Map, 1, co::map_entry(co::kObjStatusword, 0, 16), 4},
      {false, false, co::kObjTpdo1Map, 2, co::map_entry(co::kObjTorqueActual, 0, 16), 4},
      {false, false, co::kObjTpdo1Map, 3, co::map_entry(co::kObjPositionActual, 0, 32), 4},
      {false, false, co::kObjTpdo1Map, 0, 3, 1},
      {false, false, co::kObjTpdo1Comm, 2, co::kTransmissionSync1, 1},
      {false, false, co::kObjTpdo1Comm, 1, tpdo_id, 4},
      {false, false, co::kObjMaxTorque, 0, v.max_torque_permille, 2},
      {false, false, co::kObjProducerHeartbeat, 0, v.producer_heartbeat_ms, 2},
      {false, false, co::kObjConsumerHeartbeat, 1, consumer, 4},
      {false, false, co::kObjAbortConnection, 0, static_cast<std::uint16_t>(v.abort_connection_option), 2},
  }};
}

Cia402SdoResponse cia402_sdo_response(const Cia402SdoStep& s, const hal::CanFrame& f) {
  Cia402SdoResponse r;
  if (f.dlc != kSdoBytes || co::sdo_index(f) != s.index || co::sdo_subindex(f) != s.sub) return r;
  const std::uint8_t cs = f.data[0];
  if (cs == co::kSdoAbort) {
    r.outcome = Cia402SdoOutcome::kAborted;
    r.value = co::le32(f, 4);
    return r;
  }
  if (!s.upload) {
    if (cs == co::kSdoDownloadResponse) r.outcome = Cia402SdoOutcome::kDone;
    return r;
  }
  if ((cs & kUploadResponseMask) != kUploadExpeditedSized) return r;
  const unsigned unused = (cs >> 2U) & 0x03U;  // n: bytes 4 + (4 - n) .. 7 carry no data
  const std::uint32_t mask = unused == 0 ? 0xFFFFFFFFU : (1U << (8U * (4U - unused))) - 1U;
  r.value = co::le32(f, 4) & mask;
  r.outcome = s.check && r.value != s.value ? Cia402SdoOutcome::kMismatch : Cia402SdoOutcome::kDone;
  return r;
}

}  // namespace wmr::drivers
