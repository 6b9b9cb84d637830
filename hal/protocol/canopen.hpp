// CANopen CiA 301 (communication) and CiA 402 (drives) as this project uses them: COB-ids, NMT commands and
// states, expedited SDO frames, EMCY, the CiA 402 controlword commands and statusword states. Shared by the
// firmware's CANopen master (firmware/drivers/cia402_profile.*) and the emulated drive (sim/drivers/).
// Header-only, constexpr, no heap: robot code. All multi-byte CANopen data are little-endian (CiA 301 7.1).
//
// Sources: CiA 301 v4.2 (COB-ids of the predefined connection set, NMT, SDO protocol, abort codes, EMCY),
// CiA 402-2 (controlword/statusword, modes of operation); cross-checked against /work/shared/drivers.md.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::hal::canopen {

// ---- Predefined connection set (CiA 301 7.3.5), node id n in 1..127 ----
inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcyBase = 0x080;       // + n
inline constexpr std::uint32_t kCobTpdo1Base = 0x180;      // + n (drive -> master)
inline constexpr std::uint32_t kCobRpdo1Base = 0x200;      // + n (master -> drive)
inline constexpr std::uint32_t kCobSdoTxBase = 0x580;      // + n (server -> client: responses)
inline constexpr std::uint32_t kCobSdoRxBase = 0x600;      // + n (client -> server: requests)
inline constexpr std::uint32_t kCobHeartbeatBase = 0x700;  // + n (boot-up and heartbeat)
inline constexpr std::uint8_t kMinNodeId = 1;
inline constexpr std::uint8_t kMaxNodeId = 127;
inline constexpr std::uint32_t kPdoCobIdInvalid = 0x80000000U;  // bit 31 of a PDO's COB-id: PDO disabled
inline constexpr std::uint32_t kCobTpdoStep = 0x100;            // TPDOn = 0x180 + (n - 1) * 0x100 + node (n = 1..4)
inline constexpr std::uint32_t kCobRpdoStep = 0x100;            // RPDOn = 0x200 + (n - 1) * 0x100 + node
inline constexpr std::size_t kPdosPerDirection = 4;             // PDO1..4 of the predefined connection set
// Every COB-id the predefined connection set (CiA 301 7.3.5 Table 43) gives node n: what the node receives
// first (RPDO1-4, SDO rx), then what it sends (EMCY, TPDO1-4, SDO tx, heartbeat). The broadcast objects NMT
// (0x000) and SYNC (0x080) are not per node.
inline constexpr std::size_t kPredefinedIdsPerNode = 12;
[[nodiscard]] constexpr std::array<std::uint32_t, kPredefinedIdsPerNode> predefined_ids(std::uint8_t n) {
  return {0x200U + n, 0x300U + n, 0x400U + n, 0x500U + n, 0x600U + n, 0x080U + n,
          0x180U + n, 0x280U + n, 0x380U + n, 0x480U + n, 0x580U + n, 0x700U + n};
}
[[nodiscard]] constexpr std::uint32_t tpdo_cob(std::size_t pdo, std::uint8_t n) {  // pdo 0..3
  return kCobTpdo1Base + static_cast<std::uint32_t>(pdo) * kCobTpdoStep + n;
}
[[nodiscard]] constexpr std::uint32_t rpdo_cob(std::size_t pdo, std::uint8_t n) {
  return kCobRpdo1Base + static_cast<std::uint32_t>(pdo) * kCobRpdoStep + n;
}

// ---- NMT ----
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
// Heartbeat / boot-up byte (CiA 301 7.2.8.3.2.1).
enum class NmtState : std::uint8_t { kBootUp = 0x00, kStopped = 0x04, kOperational = 0x05, kPreOperational = 0x7F };

// ---- SDO (expedited only, CiA 301 7.2.4.3) ----
inline constexpr std::uint8_t kSdoDownloadRequest4 = 0x23;  // ccs 1, e=1, s=1, n = 4 - size
inline constexpr std::uint8_t kSdoDownloadRequest3 = 0x27;
inline constexpr std::uint8_t kSdoDownloadRequest2 = 0x2B;
inline constexpr std::uint8_t kSdoDownloadRequest1 = 0x2F;
inline constexpr std::uint8_t kSdoDownloadResponse = 0x60;
inline constexpr std::uint8_t kSdoUploadRequest = 0x40;
inline constexpr std::uint8_t kSdoUploadResponse4 = 0x43;
inline constexpr std::uint8_t kSdoAbort = 0x80;

// SDO abort codes (CiA 301 Table 22) used here.
inline constexpr std::uint32_t kAbortTimeout = 0x05040000U;
inline constexpr std::uint32_t kAbortCommandSpecifier = 0x05040001U;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001U;   // attempt to read a write-only object
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002U;    // attempt to write a read-only object
inline constexpr std::uint32_t kAbortNoObject = 0x06020000U;    // object does not exist
inline constexpr std::uint32_t kAbortCannotMap = 0x06040041U;   // object cannot be mapped to the PDO
inline constexpr std::uint32_t kAbortPdoLength = 0x06040042U;   // mapped objects exceed the PDO length
inline constexpr std::uint32_t kAbortLength = 0x06070010U;      // data type length does not match
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011U;  // subindex does not exist
inline constexpr std::uint32_t kAbortValueRange = 0x06090030U;  // value range of parameter exceeded
inline constexpr std::uint32_t kAbortGeneral = 0x08000000U;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022U;  // not possible in the present device state

// Bytes of an expedited SDO frame.
[[nodiscard]] constexpr std::uint16_t sdo_index(const CanFrame& f) {
  return static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8U));
}
[[nodiscard]] constexpr std::uint8_t sdo_subindex(const CanFrame& f) { return f.data[3]; }
[[nodiscard]] constexpr std::uint32_t le32(const CanFrame& f, unsigned at) {
  return static_cast<std::uint32_t>(f.data[at]) | (static_cast<std::uint32_t>(f.data[at + 1]) << 8U) |
         (static_cast<std::uint32_t>(f.data[at + 2]) << 16U) | (static_cast<std::uint32_t>(f.data[at + 3]) << 24U);
}
[[nodiscard]] constexpr std::uint16_t le16(const CanFrame& f, unsigned at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8U));
}
constexpr void put_le32(CanFrame& f, unsigned at, std::uint32_t v) {
  for (unsigned i = 0; i < 4; ++i) f.data[at + i] = static_cast<std::uint8_t>((v >> (8U * i)) & 0xFFU);
}
constexpr void put_le16(CanFrame& f, unsigned at, std::uint16_t v) {
  f.data[at] = static_cast<std::uint8_t>(v & 0xFFU);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8U);
}

[[nodiscard]] constexpr CanFrame std_frame(std::uint32_t id, std::uint8_t dlc) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}

// Expedited download (write) of size_bytes (1, 2 or 4) to node n.
[[nodiscard]] constexpr CanFrame sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                              std::uint32_t value, std::uint8_t size_bytes) {
  CanFrame f = std_frame(kCobSdoRxBase + node, 8);
  f.data[0] = static_cast<std::uint8_t>(0x23U | ((4U - size_bytes) << 2U));
  f.data[1] = static_cast<std::uint8_t>(index & 0xFFU);
  f.data[2] = static_cast<std::uint8_t>(index >> 8U);
  f.data[3] = sub;
  put_le32(f, 4, size_bytes == 4 ? value : (value & ((1U << (8U * size_bytes)) - 1U)));
  return f;
}
[[nodiscard]] constexpr CanFrame sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  CanFrame f = std_frame(kCobSdoRxBase + node, 8);
  f.data[0] = kSdoUploadRequest;
  f.data[1] = static_cast<std::uint8_t>(index & 0xFFU);
  f.data[2] = static_cast<std::uint8_t>(index >> 8U);
  f.data[3] = sub;
  return f;
}
[[nodiscard]] constexpr CanFrame nmt(NmtCommand c, std::uint8_t node) {
  CanFrame f = std_frame(kCobNmt, 2);
  f.data[0] = static_cast<std::uint8_t>(c);
  f.data[1] = node;
  return f;
}

// ---- EMCY (CiA 301 7.2.7): error code u16, error register (0x1001) u8, 5 manufacturer bytes ----
inline constexpr std::uint16_t kEmcyNoError = 0x0000;      // error reset / no error
inline constexpr std::uint16_t kEmcyHeartbeat = 0x8130;    // life guard / heartbeat error
inline constexpr std::uint16_t kEmcyOvercurrent = 0x2310;  // continuous over-current (CiA 402)
inline constexpr std::uint16_t kEmcyGeneric = 0x1000;
inline constexpr std::uint16_t kEmcyPdoLength = 0x8210;          // PDO not processed due to length error
inline constexpr std::uint16_t kEmcyPdoLengthExceeded = 0x8220;  // PDO length exceeded
inline constexpr std::uint16_t kEmcySyncLength = 0x8240;         // unexpected SYNC data length

// ---- CiA 402 objects ----
inline constexpr std::uint16_t kObjDeviceType = 0x1000;
inline constexpr std::uint16_t kObjErrorRegister = 0x1001;
inline constexpr std::uint16_t kObjCobIdSync = 0x1005;
inline constexpr std::uint16_t kObjCobIdEmcy = 0x1014;
inline constexpr std::uint16_t kObjConsumerHeartbeat = 0x1016;
inline constexpr std::uint16_t kObjProducerHeartbeat = 0x1017;
inline constexpr std::uint16_t kObjIdentity = 0x1018;
inline constexpr std::uint16_t kObjSyncCounterOverflow = 0x1019;  // 0: SYNC without counter; 2..240 (CiA 301 7.5.2.22)
inline constexpr std::uint16_t kObjRpdo1Comm = 0x1400;
inline constexpr std::uint16_t kObjRpdo1Map = 0x1600;
inline constexpr std::uint16_t kObjTpdo1Comm = 0x1800;
inline constexpr std::uint16_t kObjTpdo1Map = 0x1A00;
inline constexpr std::uint16_t kObjAbortConnection = 0x6007;
inline constexpr std::uint16_t kObjControlword = 0x6040;
inline constexpr std::uint16_t kObjStatusword = 0x6041;
inline constexpr std::uint16_t kObjQuickStopOption = 0x605A;
inline constexpr std::uint16_t kObjModesOfOperation = 0x6060;
inline constexpr std::uint16_t kObjModesDisplay = 0x6061;
inline constexpr std::uint16_t kObjPositionActual = 0x6064;
inline constexpr std::uint16_t kObjVelocityActual = 0x606C;
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;
inline constexpr std::uint16_t kObjTargetVelocity = 0x60FF;
inline constexpr std::uint16_t kObjTargetTorque = 0x6071;
inline constexpr std::uint16_t kObjMaxTorque = 0x6072;
inline constexpr std::uint16_t kObjRatedTorque = 0x6076;
inline constexpr std::uint16_t kObjTorqueActual = 0x6077;
inline constexpr std::int8_t kModeCyclicSyncTorque = 10;
inline constexpr std::uint32_t kDeviceType402 = 0x00020192U;  // profile 402 (0x0192), servo drive (bit 17)
inline constexpr std::uint16_t kDeviceProfile402 = 0x0192;
// A PDO mapping entry: index << 16 | subindex << 8 | length in bits (CiA 301 7.4.8.2).
[[nodiscard]] constexpr std::uint32_t map_entry(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
  return (static_cast<std::uint32_t>(index) << 16U) | (static_cast<std::uint32_t>(sub) << 8U) | bits;
}
inline constexpr std::uint8_t kTransmissionSync1 = 1;  // synchronous, every SYNC

// Controlword commands (CiA 402-2 Table 31; bits 0 switch on, 1 enable voltage, 2 quick stop (active low),
// 3 enable operation, 7 fault reset).
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;  // also "disable operation"
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;  // rising edge of bit 7

// Statusword states (CiA 402-2 Table 30).
enum class DriveState : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
  kUnknown,
};
[[nodiscard]] constexpr DriveState decode_statusword(std::uint16_t sw) {
  if ((sw & 0x4FU) == 0x00U) return DriveState::kNotReadyToSwitchOn;
  if ((sw & 0x4FU) == 0x40U) return DriveState::kSwitchOnDisabled;
  if ((sw & 0x6FU) == 0x21U) return DriveState::kReadyToSwitchOn;
  if ((sw & 0x6FU) == 0x23U) return DriveState::kSwitchedOn;
  if ((sw & 0x6FU) == 0x27U) return DriveState::kOperationEnabled;
  if ((sw & 0x6FU) == 0x07U) return DriveState::kQuickStopActive;
  if ((sw & 0x4FU) == 0x0FU) return DriveState::kFaultReactionActive;
  if ((sw & 0x4FU) == 0x08U) return DriveState::kFault;
  return DriveState::kUnknown;
}
// The statusword a drive reports in each state (bit 4 voltage enabled, bit 9 remote).
[[nodiscard]] constexpr std::uint16_t statusword_of(DriveState s) {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return 0x0200;
    case DriveState::kSwitchOnDisabled:
      return 0x0240;
    case DriveState::kReadyToSwitchOn:
      return 0x0231;
    case DriveState::kSwitchedOn:
      return 0x0233;
    case DriveState::kOperationEnabled:
      return 0x0237;
    case DriveState::kQuickStopActive:
      return 0x0217;
    case DriveState::kFaultReactionActive:
      return 0x021F;
    case DriveState::kFault:
      return 0x0218;
    case DriveState::kUnknown:
      return 0x0000;
  }
  return 0x0000;
}
[[nodiscard]] constexpr const char* to_string(DriveState s) {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return "not_ready_to_switch_on";
    case DriveState::kSwitchOnDisabled:
      return "switch_on_disabled";
    case DriveState::kReadyToSwitchOn:
      return "ready_to_switch_on";
    case DriveState::kSwitchedOn:
      return "switched_on";
    case DriveState::kOperationEnabled:
      return "operation_enabled";
    case DriveState::kQuickStopActive:
      return "quick_stop_active";
    case DriveState::kFaultReactionActive:
      return "fault_reaction_active";
    case DriveState::kFault:
      return "fault";
    case DriveState::kUnknown:
      return "unknown";
  }
  return "unknown";
}

// CiA 301 SYNC counter (7.2.5.2.1, object 0x1019 = kSyncCounterOverflow): 1..240, stepping by one per SYNC and
// wrapping from the overflow value to 1. In lockstep one SYNC per cycle k gives 1 + (k mod 240), so an emulator
// that knows its step unwraps the cycle index exactly.
inline constexpr std::uint8_t kSyncCounterOverflow = 240;
inline constexpr std::uint8_t kSyncCounterOverflowMin = 2;  // 1 is reserved (CiA 301 7.5.2.22)
[[nodiscard]] constexpr std::uint8_t sync_counter(std::uint64_t k) {
  return static_cast<std::uint8_t>(1U + (k % kSyncCounterOverflow));
}
[[nodiscard]] constexpr std::uint8_t next_sync_counter(std::uint8_t c) {
  return c >= kSyncCounterOverflow ? std::uint8_t{1} : static_cast<std::uint8_t>(c + 1U);
}

}  // namespace wmr::hal::canopen
