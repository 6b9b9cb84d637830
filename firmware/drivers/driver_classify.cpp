// classify() / classify_any() of every profile (driver_profile.hpp FrameClass): what a frame is to the
// profile. Pure functions of the frame and the configured ids; the profile headers say the rules.
#include <cstddef>
#include <cstdint>

#include "firmware/drivers/cia402_profile.hpp"
#include "firmware/drivers/native_profile.hpp"
#include "firmware/drivers/vesc_profile.hpp"
#include "hal/protocol/canopen.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace wmr::drivers {

namespace {

namespace proto = hal::protocol;
namespace co = hal::canopen;

// native: wheel 0 is node 1 (right), wheel 1 node 2 (left), as wmr.dbc's MotorCommand / MotorStatus.
constexpr std::uint32_t kNativeRight = static_cast<std::uint32_t>(proto::NodeId::kDriverRight);
constexpr std::uint32_t kNativeLeft = static_cast<std::uint32_t>(proto::NodeId::kDriverLeft);

FrameClass make(FrameRole role, const char* name, int wheel = -1, bool ours = false) {
  FrameClass c;
  c.role = role;
  c.name = name;
  c.wheel = wheel;
  c.ours = ours;
  return c;
}

// A remote frame on a command id moves nothing; one on a feedback id is still taken (and rejected) by take().
FrameClass native_class(const hal::CanFrame& f) {
  if (f.error || f.extended) return FrameClass{};
  if (f.rtr && (f.id == proto::kIdMotorCommandBase + kNativeRight || f.id == proto::kIdMotorCommandBase + kNativeLeft ||
                f.id == proto::kIdEStopReset)) {
    return FrameClass{};
  }
  switch (f.id) {
    case proto::kIdMotorCommandBase + kNativeRight:
      return make(FrameRole::kCommand, "MotorCommandR", 0, true);
    case proto::kIdMotorCommandBase + kNativeLeft:
      return make(FrameRole::kCommand, "MotorCommandL", 1, true);
    case proto::kIdEStopReset:
      return make(FrameRole::kReconfigure, "EStopReset");
    case proto::kIdMotorStatusBase + kNativeRight:
      return make(FrameRole::kFeedback, "MotorStatusR", 0, true);
    case proto::kIdMotorStatusBase + kNativeLeft:
      return make(FrameRole::kFeedback, "MotorStatusL", 1, true);
    case proto::kIdHeartbeatBase + kNativeRight:
      return make(FrameRole::kFeedback, "HeartbeatDriverR", 0, true);
    case proto::kIdHeartbeatBase + kNativeLeft:
      return make(FrameRole::kFeedback, "HeartbeatDriverL", 1, true);
    default:
      return FrameClass{};
  }
}

// VESC packet ids (vedderb/bldc datatypes.h, CAN_PACKET_ID) beyond the ones the profile uses.
constexpr std::uint32_t kVescSetCurrentBrake = 2, kVescSetRpm = 3, kVescSetPos = 4, kVescSetCurrentRel = 10,
                        kVescSetCurrentBrakeRel = 11, kVescSetCurrentHandbrake = 12, kVescSetCurrentHandbrakeRel = 13,
                        kVescStatus2 = 14, kVescStatus3 = 15, kVescPong = 18, kVescStatus6 = 58;
constexpr std::uint32_t kVescPacketMask = 0xFFU;
constexpr std::uint32_t kVescIdMask = 0xFFU;

// The packet byte decides the role (as the replay guard always read it: (id >> 8) & 0xFF); the profile
// itself sends / decodes only frames whose whole id is packet << 8 | controller id.
FrameClass vesc_class(const hal::CanFrame& f, const VescParams* p) {
  if (f.error || f.rtr || !f.extended) return FrameClass{};
  const std::uint32_t packet = (f.id >> 8U) & kVescPacketMask;
  const bool exact = (f.id >> 8U) == packet;
  int wheel = -1;
  if (p != nullptr && exact) {
    for (std::size_t w = 0; w < kWheels; ++w) {
      if ((f.id & kVescIdMask) == p->ids[w]) wheel = static_cast<int>(w);
    }
  }
  const bool mine = wheel >= 0;
  switch (packet) {
    case vesc::kCmdStatus:
      return make(FrameRole::kFeedback, "VESC STATUS", wheel, mine);
    case vesc::kCmdStatus4:
      return make(FrameRole::kFeedback, "VESC STATUS_4", wheel, mine);
    case vesc::kCmdStatus5:
      return make(FrameRole::kFeedback, "VESC STATUS_5", wheel, mine);
    case kVescStatus2:
      return make(FrameRole::kFeedback, "VESC STATUS_2", wheel);
    case kVescStatus3:
      return make(FrameRole::kFeedback, "VESC STATUS_3", wheel);
    case kVescPong:
      return make(FrameRole::kFeedback, "VESC PONG", wheel);
    case kVescStatus6:
      return make(FrameRole::kFeedback, "VESC STATUS_6", wheel);
    case vesc::kCmdSetDuty:
      return make(FrameRole::kCommand, "VESC SET_DUTY", wheel, mine);
    case vesc::kCmdSetCurrent:
      return make(FrameRole::kCommand, "VESC SET_CURRENT", wheel, mine);
    case kVescSetCurrentBrake:
      return make(FrameRole::kCommand, "VESC SET_CURRENT_BRAKE", wheel);
    case kVescSetRpm:
      return make(FrameRole::kCommand, "VESC SET_RPM", wheel);
    case kVescSetPos:
      return make(FrameRole::kCommand, "VESC SET_POS", wheel);
    case kVescSetCurrentRel:
      return make(FrameRole::kCommand, "VESC SET_CURRENT_REL", wheel);
    case kVescSetCurrentBrakeRel:
      return make(FrameRole::kCommand, "VESC SET_CURRENT_BRAKE_REL", wheel);
    case kVescSetCurrentHandbrake:
      return make(FrameRole::kCommand, "VESC SET_CURRENT_HANDBRAKE", wheel);
    case kVescSetCurrentHandbrakeRel:
      return make(FrameRole::kCommand, "VESC SET_CURRENT_HANDBRAKE_REL", wheel);
    default:
      return make(FrameRole::kReconfigure, "VESC command", wheel);  // buffers, configuration, SHUTDOWN
  }
}

constexpr std::uint32_t kCobLssMaster = 0x7E5;     // CiA 305 LSS master -> slaves
constexpr std::uint32_t kCobFunctionMask = 0x780;  // CiA 301 function code (bits 10-7)
constexpr std::uint32_t kCobNodeMask = 0x7F;
constexpr std::uint32_t kCobTpdo2 = 0x280, kCobTpdo3 = 0x380, kCobTpdo4 = 0x480;
constexpr std::uint32_t kCobRpdo2 = 0x300, kCobRpdo3 = 0x400, kCobRpdo4 = 0x500;
constexpr std::uint8_t kNmtDlc = 2;

FrameClass cia402_class(const hal::CanFrame& f, const Cia402Params* p) {
  if (f.error || f.extended) return FrameClass{};
  const std::uint32_t fn = f.id & kCobFunctionMask;
  const std::uint32_t node = f.id & kCobNodeMask;
  int wheel = -1;
  if (p != nullptr) {
    for (std::size_t w = 0; w < kWheels; ++w) {
      if (node == p->node_id[w]) wheel = static_cast<int>(w);
    }
  }
  const bool mine = wheel >= 0 && !f.rtr;  // take() and emit() handle data frames only
  if (f.id == co::kCobNmt) {
    int to = -1;
    if (p != nullptr && f.dlc == kNmtDlc) {
      for (std::size_t w = 0; w < kWheels; ++w) {
        if (f.data[1] == p->node_id[w]) to = static_cast<int>(w);
      }
    }
    return make(FrameRole::kReconfigure, "CANopen NMT", to, to >= 0 && !f.rtr);
  }
  if (f.id == co::kCobSync) return make(FrameRole::kCommand, "CANopen SYNC");
  if (f.id == kCobLssMaster) return make(FrameRole::kReconfigure, "CANopen LSS request");
  if (node == 0U) return FrameClass{};
  switch (fn) {
    case co::kCobRpdo1Base:
      return make(FrameRole::kCommand, "CANopen RPDO1", wheel, mine);
    case kCobRpdo2:
      return make(FrameRole::kCommand, "CANopen RPDO2", wheel);
    case kCobRpdo3:
      return make(FrameRole::kCommand, "CANopen RPDO3", wheel);
    case kCobRpdo4:
      return make(FrameRole::kCommand, "CANopen RPDO4", wheel);
    case co::kCobSdoRxBase:
      return make(FrameRole::kReconfigure, "CANopen SDO request", wheel, mine);
    case co::kCobTpdo1Base:
      return make(FrameRole::kFeedback, "CANopen TPDO1", wheel, mine);
    case kCobTpdo2:
      return make(FrameRole::kFeedback, "CANopen TPDO2", wheel);
    case kCobTpdo3:
      return make(FrameRole::kFeedback, "CANopen TPDO3", wheel);
    case kCobTpdo4:
      return make(FrameRole::kFeedback, "CANopen TPDO4", wheel);
    case co::kCobSdoTxBase:
      return make(FrameRole::kFeedback, "CANopen SDO response", wheel, mine);
    case co::kCobEmcyBase:
      return make(FrameRole::kFeedback, "CANopen EMCY", wheel, mine);
    case co::kCobHeartbeatBase:
      if (p == nullptr) return make(FrameRole::kReconfigure, "CANopen heartbeat");
      if (wheel >= 0) return make(FrameRole::kFeedback, "CANopen heartbeat", wheel, mine);
      if (node == p->master_node_id) return make(FrameRole::kReconfigure, "CANopen heartbeat");
      return FrameClass{};
    default:
      return FrameClass{};
  }
}

}  // namespace

FrameClass NativeProfile::classify(const hal::CanFrame& f) const { return native_class(f); }
FrameClass NativeProfile::classify_any(const hal::CanFrame& f) {
  FrameClass c = native_class(f);
  c.wheel = -1;
  c.ours = false;
  return c;
}

FrameClass VescProfile::classify(const hal::CanFrame& f) const { return vesc_class(f, &params_); }
FrameClass VescProfile::classify_any(const hal::CanFrame& f) { return vesc_class(f, nullptr); }

FrameClass Cia402Profile::classify(const hal::CanFrame& f) const { return cia402_class(f, &params_); }
FrameClass Cia402Profile::classify_any(const hal::CanFrame& f) { return cia402_class(f, nullptr); }

}  // namespace wmr::drivers
