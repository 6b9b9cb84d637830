#include "sim/drivers/cia402_drive.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wmr::sim::drivers {

namespace co = hal::canopen;
using co::DriveState;

namespace {

constexpr double kTimeEps_s = 1e-9;
constexpr std::uint8_t kMaxMapEntries = 8;
constexpr unsigned kMaxPdoBits = 64;
constexpr std::uint32_t kVendorId = 0x00000571U;  // emulator identity (not a registered CiA vendor id)
constexpr std::uint32_t kProductCode = 0x0000402AU;
constexpr std::uint32_t kRevision = 0x00010000U;
constexpr std::uint8_t kErrRegGeneric = 0x01;        // 0x1001 bit 0
constexpr std::uint8_t kErrRegCurrent = 0x02;        // bit 1
constexpr std::uint8_t kErrRegCommunication = 0x10;  // bit 4
constexpr double kPermille = 1000.0;
constexpr double kMilli = 1000.0;
constexpr double kQuickStopRamp_s = 0.1;  // quick stop -> Switch on disabled (605A = 2)

constexpr std::size_t kPdos = co::kPdosPerDirection;
constexpr std::uint16_t kTransmissionEvent = 0xFF;  // event driven (manufacturer specific): the default
constexpr std::uint16_t kMapToComm = 0x200;         // 0x16xx -> 0x14xx, 0x1Axx -> 0x18xx

bool in(std::uint16_t index, std::uint16_t first) { return index >= first && index < first + kPdos; }
bool is_comm(std::uint16_t index) { return in(index, co::kObjRpdo1Comm) || in(index, co::kObjTpdo1Comm); }
bool is_map(std::uint16_t index) { return in(index, co::kObjRpdo1Map) || in(index, co::kObjTpdo1Map); }
std::uint16_t comm_of_map(std::uint16_t map_index) { return static_cast<std::uint16_t>(map_index - kMapToComm); }
std::uint16_t idx(std::uint16_t first, std::size_t pdo) { return static_cast<std::uint16_t>(first + pdo); }

// CiA 402 predefined PDO mappings (the "factory default" a stock drive ships with, CiA 402-3 predefined
// connection set as drive vendors document it): every PDO carries the control/statusword first.
struct DefaultMap {
  std::uint32_t entries[2];
  std::uint8_t count;
};
constexpr DefaultMap kRpdoDefault[kPdos] = {
    {{co::map_entry(co::kObjControlword, 0, 16), 0}, 1},
    {{co::map_entry(co::kObjControlword, 0, 16), co::map_entry(co::kObjModesOfOperation, 0, 8)}, 2},
    {{co::map_entry(co::kObjControlword, 0, 16), co::map_entry(co::kObjTargetPosition, 0, 32)}, 2},
    {{co::map_entry(co::kObjControlword, 0, 16), co::map_entry(co::kObjTargetVelocity, 0, 32)}, 2},
};
constexpr DefaultMap kTpdoDefault[kPdos] = {
    {{co::map_entry(co::kObjStatusword, 0, 16), 0}, 1},
    {{co::map_entry(co::kObjStatusword, 0, 16), co::map_entry(co::kObjModesDisplay, 0, 8)}, 2},
    {{co::map_entry(co::kObjStatusword, 0, 16), co::map_entry(co::kObjPositionActual, 0, 32)}, 2},
    {{co::map_entry(co::kObjStatusword, 0, 16), co::map_entry(co::kObjVelocityActual, 0, 32)}, 2},
};

}  // namespace

Cia402Drive::Cia402Drive(const Cia402DriveOptions& options)
    : options_(options), sdo_(options.node_id, od_), nmt_(options.node_id) {
  build_dictionary();
  sdo_.inject_abort(options_.sdo_abort);
  od_.set_write_hook([this](std::uint16_t i, std::uint8_t s, std::int64_t v) { return check_write(i, s, v); });
  od_.set_written_hook([this](std::uint16_t i, std::uint8_t s) { written(i, s); });
}

void Cia402Drive::build_dictionary() {
  const std::uint8_t n = options_.node_id;
  using T = OdType;
  using A = OdAccess;
  auto add = [this](std::uint16_t index, std::uint8_t sub, const char* name, T type, A access, std::int64_t value,
                    bool pdo = false, const char* object = "") {
    od_.add(OdEntry{index, sub, name, type, access, value, pdo, value, object});
  };
  add(co::kObjDeviceType, 0, "Device type", T::kU32, A::kConst, co::kDeviceType402);
  add(co::kObjErrorRegister, 0, "Error register", T::kU8, A::kRo, 0);
  add(co::kObjConsumerHeartbeat, 0, "Highest sub-index supported", T::kU8, A::kConst, 1, false,
      "Consumer heartbeat time");
  add(co::kObjConsumerHeartbeat, 1, "Consumer heartbeat time 1", T::kU32, A::kRw, 0, false, "Consumer heartbeat time");
  add(co::kObjProducerHeartbeat, 0, "Producer heartbeat time", T::kU16, A::kRw, 0);
  add(co::kObjIdentity, 0, "Highest sub-index supported", T::kU8, A::kConst, 4, false, "Identity object");
  add(co::kObjIdentity, 1, "Vendor-ID", T::kU32, A::kRo, kVendorId, false, "Identity object");
  add(co::kObjIdentity, 2, "Product code", T::kU32, A::kRo, kProductCode, false, "Identity object");
  add(co::kObjIdentity, 3, "Revision number", T::kU32, A::kRo, kRevision, false, "Identity object");
  add(co::kObjIdentity, 4, "Serial number", T::kU32, A::kRo, n, false, "Identity object");
  add(co::kObjCobIdSync, 0, "COB-ID SYNC", T::kU32, A::kRw, co::kCobSync);
  add(co::kObjCobIdEmcy, 0, "COB-ID EMCY", T::kU32, A::kRw, co::kCobEmcyBase + n);
  add(co::kObjSyncCounterOverflow, 0, "Synchronous counter overflow value", T::kU8, A::kRw, 0);
  static const char* const kMapNames[kMaxMapEntries] = {"Mapping entry 1", "Mapping entry 2", "Mapping entry 3",
                                                        "Mapping entry 4", "Mapping entry 5", "Mapping entry 6",
                                                        "Mapping entry 7", "Mapping entry 8"};
  static const char* const kRpdoComm[kPdos] = {"RPDO1 communication parameter", "RPDO2 communication parameter",
                                               "RPDO3 communication parameter", "RPDO4 communication parameter"};
  static const char* const kRpdoMap[kPdos] = {"RPDO1 mapping parameter", "RPDO2 mapping parameter",
                                              "RPDO3 mapping parameter", "RPDO4 mapping parameter"};
  static const char* const kTpdoComm[kPdos] = {"TPDO1 communication parameter", "TPDO2 communication parameter",
                                               "TPDO3 communication parameter", "TPDO4 communication parameter"};
  static const char* const kTpdoMap[kPdos] = {"TPDO1 mapping parameter", "TPDO2 mapping parameter",
                                              "TPDO3 mapping parameter", "TPDO4 mapping parameter"};
  for (std::size_t p = 0; p < kPdos; ++p) {
    add(idx(co::kObjRpdo1Comm, p), 0, "Highest sub-index supported", T::kU8, A::kConst, 2, false, kRpdoComm[p]);
    add(idx(co::kObjRpdo1Comm, p), 1, "COB-ID used by RPDO", T::kU32, A::kRw, co::rpdo_cob(p, n), false, kRpdoComm[p]);
    add(idx(co::kObjRpdo1Comm, p), 2, "Transmission type", T::kU8, A::kRw, kTransmissionEvent, false, kRpdoComm[p]);
    add(idx(co::kObjRpdo1Map, p), 0, "Number of mapped objects", T::kU8, A::kRw, kRpdoDefault[p].count, false,
        kRpdoMap[p]);
    add(idx(co::kObjTpdo1Comm, p), 0, "Highest sub-index supported", T::kU8, A::kConst, 2, false, kTpdoComm[p]);
    add(idx(co::kObjTpdo1Comm, p), 1, "COB-ID used by TPDO", T::kU32, A::kRw, co::tpdo_cob(p, n), false, kTpdoComm[p]);
    add(idx(co::kObjTpdo1Comm, p), 2, "Transmission type", T::kU8, A::kRw, kTransmissionEvent, false, kTpdoComm[p]);
    add(idx(co::kObjTpdo1Map, p), 0, "Number of mapped objects", T::kU8, A::kRw, kTpdoDefault[p].count, false,
        kTpdoMap[p]);
    for (std::uint8_t s = 1; s <= kMaxMapEntries; ++s) {
      const std::int64_t r = s <= 2 ? kRpdoDefault[p].entries[s - 1] : 0;
      const std::int64_t t = s <= 2 ? kTpdoDefault[p].entries[s - 1] : 0;
      add(idx(co::kObjRpdo1Map, p), s, kMapNames[s - 1], T::kU32, A::kRw, r, false, kRpdoMap[p]);
      add(idx(co::kObjTpdo1Map, p), s, kMapNames[s - 1], T::kU32, A::kRw, t, false, kTpdoMap[p]);
    }
  }
  add(co::kObjAbortConnection, 0, "Abort connection option code", T::kI16, A::kRw, 1);
  add(0x603F, 0, "Error code", T::kU16, A::kRo, 0, true);
  add(co::kObjControlword, 0, "Controlword", T::kU16, A::kRw, 0, true);
  add(co::kObjStatusword, 0, "Statusword", T::kU16, A::kRo, co::statusword_of(DriveState::kSwitchOnDisabled), true);
  add(co::kObjQuickStopOption, 0, "Quick stop option code", T::kI16, A::kRw, 2);
  add(co::kObjModesOfOperation, 0, "Modes of operation", T::kI8, A::kRw, 0, true);
  add(co::kObjModesDisplay, 0, "Modes of operation display", T::kI8, A::kRo, 0, true);
  add(co::kObjPositionActual, 0, "Position actual value", T::kI32, A::kRo, 0, true);
  add(co::kObjVelocityActual, 0, "Velocity actual value", T::kI32, A::kRo, 0, true);
  add(co::kObjTargetTorque, 0, "Target torque", T::kI16, A::kRw, 0, true);
  add(co::kObjMaxTorque, 0, "Max torque", T::kU16, A::kRw, options_.max_torque_permille, true);
  add(co::kObjRatedTorque, 0, "Motor rated torque", T::kU32, A::kRw, options_.rated_torque_mNm);
  add(co::kObjTorqueActual, 0, "Torque actual value", T::kI16, A::kRo, 0, true);
  add(co::kObjTargetPosition, 0, "Target position", T::kI32, A::kRw, 0, true);
  add(co::kObjTargetVelocity, 0, "Target velocity", T::kI32, A::kRw, 0, true);
}

bool Cia402Drive::pdo_valid(std::uint16_t comm_index) const {
  return (static_cast<std::uint32_t>(od_.get(comm_index, 1)) & co::kPdoCobIdInvalid) == 0;
}

std::uint32_t Cia402Drive::check_write(std::uint16_t index, std::uint8_t sub, std::int64_t value) {
  if (index == co::kObjModesOfOperation) {
    // Only cyclic synchronous torque (10) is implemented.
    return value == co::kModeCyclicSyncTorque ? 0 : co::kAbortValueRange;
  }
  if (index == co::kObjAbortConnection) return value >= 0 && value <= 3 ? 0 : co::kAbortValueRange;
  if (index == co::kObjQuickStopOption) return value >= 0 && value <= 8 ? 0 : co::kAbortValueRange;
  if (index == co::kObjRatedTorque) return value > 0 ? 0 : co::kAbortValueRange;
  if (index == co::kObjSyncCounterOverflow) {
    // CiA 301 7.5.2.22: 0 (SYNC without counter) or 2..240.
    if (value == 1 || value > co::kSyncCounterOverflow) return co::kAbortValueRange;
    return 0;
  }
  if (is_comm(index) && sub == 1) {
    const auto v = static_cast<std::uint32_t>(value);
    const auto old = static_cast<std::uint32_t>(od_.get(index, 1));
    const bool was_valid = (old & co::kPdoCobIdInvalid) == 0;
    const bool stays_valid = (v & co::kPdoCobIdInvalid) == 0;
    if ((v & 0x1FFFF800U & ~co::kPdoCobIdInvalid) != 0) return co::kAbortValueRange;  // 29-bit / reserved bits
    // CiA 301 7.5.2.35: the COB-id of a valid PDO may not be changed.
    if (was_valid && stays_valid && (v & 0x7FFU) != (old & 0x7FFU)) return co::kAbortValueRange;
    return 0;
  }
  if (is_comm(index) && sub == 2) {
    return (value >= 0 && value <= 240) || value == 0xFE || value == 0xFF ? 0 : co::kAbortValueRange;
  }
  if (is_map(index)) {
    // CiA 301 7.5.2.36: mapping changes only with the PDO disabled and (entries) with sub 0 = 0.
    if (pdo_valid(comm_of_map(index))) return co::kAbortDeviceState;
    const bool rpdo = in(index, co::kObjRpdo1Map);
    auto check_entry = [&](std::uint32_t e) -> std::uint32_t {
      const auto obj = static_cast<std::uint16_t>(e >> 16U);
      const auto osub = static_cast<std::uint8_t>((e >> 8U) & 0xFFU);
      const auto bits = static_cast<std::uint8_t>(e & 0xFFU);
      const OdEntry* o = od_.find(obj, osub);
      if (o == nullptr) return od_.has_index(obj) ? co::kAbortNoSubindex : co::kAbortNoObject;
      if (!o->pdo_mappable || bits != 8U * size_of(o->type)) return co::kAbortCannotMap;
      if (rpdo && o->access != OdAccess::kRw) return co::kAbortCannotMap;
      return 0;
    };
    if (sub == 0) {
      if (value < 0 || value > kMaxMapEntries) return co::kAbortValueRange;
      unsigned total = 0;
      for (std::uint8_t s = 1; s <= value; ++s) {
        const auto e = static_cast<std::uint32_t>(od_.get(index, s));
        if (const std::uint32_t c = check_entry(e); c != 0) return c;
        total += e & 0xFFU;
      }
      return total <= kMaxPdoBits ? 0 : co::kAbortPdoLength;
    }
    if (od_.get(index, 0) != 0) return co::kAbortDeviceState;
    return value == 0 ? 0 : check_entry(static_cast<std::uint32_t>(value));
  }
  return 0;
}

void Cia402Drive::written(std::uint16_t index, std::uint8_t /*sub*/) {
  if (index == co::kObjControlword) controlword(static_cast<std::uint16_t>(od_.get(index, 0)));
  if (index == co::kObjModesOfOperation) od_.set(co::kObjModesDisplay, 0, od_.get(index, 0));
}

std::uint16_t Cia402Drive::statusword() const { return co::statusword_of(state_); }

void Cia402Drive::controlword(std::uint16_t cw) {
  const bool reset_edge = (cw & co::kCwFaultReset) != 0 && (last_cw_ & co::kCwFaultReset) == 0;
  last_cw_ = cw;
  switch (state_) {
    case DriveState::kFault:
      if (reset_edge) {  // transition 15
        state_ = DriveState::kSwitchOnDisabled;
        od_.set(co::kObjErrorRegister, 0, 0);
        od_.set(0x603F, 0, 0);
        emcy(co::kEmcyNoError, scratch_);  // error reset
      }
      break;
    case DriveState::kFaultReactionActive:
    case DriveState::kNotReadyToSwitchOn:
    case DriveState::kUnknown:
      break;
    default: {
      if ((cw & co::kCwFaultReset) != 0) break;  // bit 7 set: no other command acts (CiA 402-2 Table 31)
      const bool disable_voltage = (cw & 0x02U) == 0;
      const bool quick_stop = (cw & 0x06U) == 0x02U;
      const bool shutdown = (cw & 0x07U) == 0x06U;
      const bool switch_on = (cw & 0x0FU) == 0x07U;
      const bool enable = (cw & 0x0FU) == 0x0FU;
      const DriveState s = state_;
      if (disable_voltage) {
        state_ = DriveState::kSwitchOnDisabled;  // 7, 9, 10, 12
      } else if (quick_stop) {
        state_ = s == DriveState::kOperationEnabled  ? DriveState::kQuickStopActive  // 11
                 : s == DriveState::kQuickStopActive ? s
                                                     : DriveState::kSwitchOnDisabled;  // 7, 10
      } else if (shutdown) {
        if (s == DriveState::kSwitchOnDisabled || s == DriveState::kSwitchedOn || s == DriveState::kOperationEnabled) {
          state_ = DriveState::kReadyToSwitchOn;  // 2, 6, 8
        }
      } else if (switch_on) {
        if (s == DriveState::kReadyToSwitchOn || s == DriveState::kOperationEnabled) state_ = DriveState::kSwitchedOn;
      } else if (enable) {
        if (s == DriveState::kSwitchedOn || s == DriveState::kReadyToSwitchOn) state_ = DriveState::kOperationEnabled;
        const std::int64_t qs = od_.get(co::kObjQuickStopOption, 0);
        if (s == DriveState::kQuickStopActive && qs >= 5) state_ = DriveState::kOperationEnabled;  // 16
      }
      break;
    }
  }
  od_.set(co::kObjStatusword, 0, statusword());
}

void Cia402Drive::emcy(std::uint16_t code, std::vector<hal::CanFrame>& out) {
  if (nmt_.state() == co::NmtState::kStopped || nmt_.state() == co::NmtState::kBootUp) return;
  hal::CanFrame f = co::std_frame(co::kCobEmcyBase + options_.node_id, 8);
  co::put_le16(f, 0, code);
  f.data[2] = static_cast<std::uint8_t>(od_.get(co::kObjErrorRegister, 0));
  out.push_back(f);
  ++counters_.emcys;
}

void Cia402Drive::enter_fault(std::uint16_t code, double /*t_s*/, std::vector<hal::CanFrame>& out) {
  state_ = DriveState::kFault;  // via Fault reaction active (13, 14): the torque is 0 at once
  std::uint8_t reg = kErrRegGeneric;
  if ((code & 0xF000U) == 0x2000U) reg |= kErrRegCurrent;
  if ((code & 0xF000U) == 0x8000U) reg |= kErrRegCommunication;
  od_.set(co::kObjErrorRegister, 0, reg);
  od_.set(0x603F, 0, code);
  od_.set(co::kObjStatusword, 0, statusword());
  emcy(code, out);
}

void Cia402Drive::abort_connection(double t_s, std::vector<hal::CanFrame>& out) {
  if (state_ != DriveState::kOperationEnabled) return;
  switch (od_.get(co::kObjAbortConnection, 0)) {
    case 1:
      enter_fault(co::kEmcyHeartbeat, t_s, out);
      break;
    case 2:
      state_ = DriveState::kSwitchOnDisabled;
      break;
    case 3:
      state_ = DriveState::kQuickStopActive;
      break;
    default:
      break;
  }
  od_.set(co::kObjStatusword, 0, statusword());
}

void Cia402Drive::power_on(double t_s, std::vector<hal::CanFrame>& out) {
  if (options_.never_boot) return;
  od_.reset_range(0x1000, 0xFFFF);
  state_ = options_.fault_at_start ? DriveState::kFault : DriveState::kSwitchOnDisabled;
  last_cw_ = 0;
  booted_ = true;
  nmt_.boot(t_s, out);
  if (options_.fault_at_start) {
    enter_fault(options_.start_fault_code, t_s, out);
  }
  od_.set(co::kObjStatusword, 0, statusword());
}

void Cia402Drive::reset_communication(double t_s, std::vector<hal::CanFrame>& out) {
  od_.reset_range(0x1000, 0x1FFF);
  // The error register is an application object in practice: keep it consistent with the state.
  if (state_ == DriveState::kFault) {
    const std::uint16_t code = static_cast<std::uint16_t>(od_.get(0x603F, 0));
    std::uint8_t reg = kErrRegGeneric;
    if ((code & 0xF000U) == 0x2000U) reg |= kErrRegCurrent;
    od_.set(co::kObjErrorRegister, 0, reg);
  }
  pending_rpdo_ = {};
  previous_count_ = 0;
  nmt_.boot(t_s, out);
}

unsigned Cia402Drive::mapped_bits(std::uint16_t map_index) const {
  unsigned bits = 0;
  const auto n = static_cast<std::uint8_t>(od_.get(map_index, 0));
  for (std::uint8_t s = 1; s <= n; ++s) bits += static_cast<std::uint32_t>(od_.get(map_index, s)) & 0xFFU;
  return bits;
}

void Cia402Drive::apply_rpdo(std::size_t pdo, const hal::CanFrame& f) {
  const std::uint16_t map = idx(co::kObjRpdo1Map, pdo);
  const auto n = static_cast<std::uint8_t>(od_.get(map, 0));
  unsigned bit = 0;
  for (std::uint8_t s = 1; s <= n; ++s) {
    const auto e = static_cast<std::uint32_t>(od_.get(map, s));
    const unsigned bits = e & 0xFFU;
    std::uint32_t raw = 0;
    for (unsigned b = 0; b < bits / 8U; ++b) raw |= static_cast<std::uint32_t>(f.data[bit / 8U + b]) << (8U * b);
    bit += bits;
    // A value the object refuses (e.g. modes of operation other than 10) is dropped, as an SDO write would be.
    if (od_.write(static_cast<std::uint16_t>(e >> 16U), static_cast<std::uint8_t>((e >> 8U) & 0xFFU), raw, 0, false) !=
        0) {
      ++counters_.rpdo_values_refused;
    }
  }
  const auto target = static_cast<std::int16_t>(od_.get(co::kObjTargetTorque, 0));
  if (target != 0 && state_ != DriveState::kOperationEnabled) ++counters_.torque_refused;
}

hal::CanFrame Cia402Drive::build_tpdo(std::size_t pdo) const {
  const std::uint16_t map = idx(co::kObjTpdo1Map, pdo);
  const auto n = static_cast<std::uint8_t>(od_.get(map, 0));
  hal::CanFrame f = co::std_frame(static_cast<std::uint32_t>(od_.get(idx(co::kObjTpdo1Comm, pdo), 1)) & 0x7FFU, 0);
  unsigned bit = 0;
  for (std::uint8_t s = 1; s <= n; ++s) {
    const auto e = static_cast<std::uint32_t>(od_.get(map, s));
    const unsigned bits = e & 0xFFU;
    const auto raw =
        static_cast<std::uint32_t>(static_cast<std::uint64_t>(od_.get(static_cast<std::uint16_t>(e >> 16U),
                                                                      static_cast<std::uint8_t>((e >> 8U) & 0xFFU))) &
                                   0xFFFFFFFFULL);
    for (unsigned b = 0; b < bits / 8U; ++b)
      f.data[bit / 8U + b] = static_cast<std::uint8_t>((raw >> (8U * b)) & 0xFFU);
    bit += bits;
  }
  f.dlc = static_cast<std::uint8_t>(bit / 8U);
  return f;
}

double Cia402Drive::motor_torque_Nm() const {
  if (state_ != DriveState::kOperationEnabled || nmt_.state() != co::NmtState::kOperational ||
      od_.get(co::kObjModesOfOperation, 0) != co::kModeCyclicSyncTorque) {
    return 0.0;
  }
  const auto max = static_cast<double>(od_.get(co::kObjMaxTorque, 0));
  const double permille = std::clamp(static_cast<double>(od_.get(co::kObjTargetTorque, 0)), -max, max);
  return permille / kPermille * static_cast<double>(od_.get(co::kObjRatedTorque, 0)) / kMilli;
}

void Cia402Drive::set_wheel_angle(double wheel_rad) {
  const double inc = wheel_rad / (2.0 * std::numbers::pi) * options_.gear_ratio *
                     static_cast<double>(options_.increments_per_motor_rev);
  const auto wrapped = static_cast<std::int32_t>(
      static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround(inc)) & 0xFFFFFFFFULL));
  od_.set(co::kObjPositionActual, 0, wrapped);
}

void Cia402Drive::on_frame(const hal::CanFrame& f, double t_s, std::vector<hal::CanFrame>& out) {
  if (!booted_ || f.extended || f.rtr || f.error) return;
  scratch_.clear();
  if (f.id == co::kCobNmt) {
    const co::NmtState before = nmt_.state();
    switch (nmt_.on_nmt(f)) {
      case NmtEvent::kResetNode:
        power_on(t_s, out);
        return;
      case NmtEvent::kResetCommunication:
        reset_communication(t_s, out);
        return;
      case NmtEvent::kStateChanged:
        if (before == co::NmtState::kOperational) abort_connection(t_s, out);
        break;
      case NmtEvent::kNone:
        break;
    }
    return;
  }
  if (f.id == co::kCobSdoRxBase + options_.node_id) {
    if (nmt_.state() == co::NmtState::kStopped) return;  // no SDO in stopped
    if (const auto r = sdo_.handle(f)) out.push_back(*r);
    for (const hal::CanFrame& e : scratch_) out.push_back(e);
    return;
  }
  const auto watch = static_cast<std::uint32_t>(od_.get(co::kObjConsumerHeartbeat, 1));
  nmt_.on_heartbeat(f, t_s, static_cast<std::uint8_t>((watch >> 16U) & 0x7FU));
  if (nmt_.state() != co::NmtState::kOperational) {
    if (f.id == co::kCobRpdo1Base + options_.node_id) ++counters_.rpdos_ignored;
    return;
  }
  for (std::size_t p = 0; p < kPdos; ++p) {
    const std::uint16_t comm = idx(co::kObjRpdo1Comm, p);
    if (!pdo_valid(comm) || f.id != (static_cast<std::uint32_t>(od_.get(comm, 1)) & 0x7FFU)) continue;
    const unsigned bits = mapped_bits(idx(co::kObjRpdo1Map, p));
    if (f.dlc * 8U < bits) {
      ++counters_.rpdos_ignored;  // CiA 301: too short a PDO is not processed (EMCY 0x8210)
      emcy(co::kEmcyPdoLength, out);
      return;
    }
    // Too long: processed, and reported (EMCY 0x8220), as CANopenNode's CO_PDO_receive does.
    if (f.dlc * 8U > bits) emcy(co::kEmcyPdoLengthExceeded, out);
    if (p == 0) {
      ++counters_.rpdos;
    } else {
      ++counters_.rpdos_other;
    }
    const std::int64_t type = od_.get(comm, 2);
    if (options_.actuate_on_sync && type >= 1 && type <= 240) {
      pending_[p] = f;
      pending_rpdo_[p] = true;
    } else {
      apply_rpdo(p, f);
    }
    for (const hal::CanFrame& e : scratch_) out.push_back(e);
    return;
  }
  if (f.id == co::kCobRpdo1Base + options_.node_id) ++counters_.rpdos_ignored;
}

void Cia402Drive::timers(double t_s, std::vector<hal::CanFrame>& out) {
  if (!booted_) return;
  if (options_.heartbeat_stop_s >= 0.0 && t_s >= options_.heartbeat_stop_s - kTimeEps_s)
    nmt_.set_producer_stopped(true);
  nmt_.produce(t_s, static_cast<std::uint16_t>(od_.get(co::kObjProducerHeartbeat, 0)), out);
  const auto watch = static_cast<std::uint32_t>(od_.get(co::kObjConsumerHeartbeat, 1));
  if (nmt_.consumer_expired(t_s, static_cast<std::uint16_t>(watch & 0xFFFFU))) {
    ++counters_.heartbeat_events;
    if (state_ == DriveState::kOperationEnabled && od_.get(co::kObjAbortConnection, 0) == 1) {
      abort_connection(t_s, out);  // the fault's EMCY carries 0x8130
    } else {
      emcy(co::kEmcyHeartbeat, out);
      abort_connection(t_s, out);
    }
  }
  if (!injected_fault_done_ && options_.fault_at_s >= 0.0 && t_s >= options_.fault_at_s - kTimeEps_s) {
    injected_fault_done_ = true;
    enter_fault(options_.fault_code, t_s, out);
  }
  if (!quick_stop_done_ && options_.quick_stop_at_s >= 0.0 && t_s >= options_.quick_stop_at_s - kTimeEps_s) {
    quick_stop_done_ = true;  // the drive's own quick-stop input
    if (state_ == DriveState::kOperationEnabled) state_ = DriveState::kQuickStopActive;
  }
  // Quick stop with option 0..4: the motion stops (torque 0 at once in torque mode), then after the ramp
  // time Switch on disabled; 5..8 stay in Quick stop active.
  if (state_ != DriveState::kQuickStopActive) {
    qs_since_s_ = -1.0;
  } else if (qs_since_s_ < 0.0) {
    qs_since_s_ = t_s;
  } else if (od_.get(co::kObjQuickStopOption, 0) <= 4 && t_s - qs_since_s_ >= kQuickStopRamp_s - kTimeEps_s) {
    state_ = DriveState::kSwitchOnDisabled;
  }
  od_.set(co::kObjStatusword, 0, statusword());
}

void Cia402Drive::tick(double t_s, std::vector<hal::CanFrame>& out) { timers(t_s, out); }

bool Cia402Drive::sync_length_ok(const hal::CanFrame& sync) const {
  // CiA 301 7.2.5: 0x1019 = 0 -> SYNC without data; 2..240 -> one byte, the counter.
  const std::int64_t overflow = od_.get(co::kObjSyncCounterOverflow, 0);
  return overflow == 0 ? sync.dlc == 0 : sync.dlc == 1;
}

void Cia402Drive::on_sync(const hal::CanFrame& sync, double t_s, std::vector<hal::CanFrame>& out) {
  if (!booted_) return;
  ++counters_.syncs;
  scratch_.clear();
  // A stock consumer (CANopenNode CO_SYNC_receive, lely) takes no SYNC of the wrong length: EMCY 0x8240, no
  // synchronous PDO acts or is sent (the timers run on).
  const bool length_ok = sync_length_ok(sync);
  if (length_ok) {
    for (std::size_t p = 0; p < kPdos; ++p) {
      if (!pending_rpdo_[p]) continue;
      pending_rpdo_[p] = false;
      apply_rpdo(p, pending_[p]);
    }
  }
  for (const hal::CanFrame& e : scratch_) out.push_back(e);
  timers(t_s, out);
  if (!length_ok) {
    ++counters_.sync_length_errors;
    emcy(co::kEmcySyncLength, out);
    return;
  }
  const double target_permille =
      motor_torque_Nm() * kMilli * kPermille / static_cast<double>(od_.get(co::kObjRatedTorque, 0));
  if (options_.torque_time_constant_s > 0.0 && torque_sampled_) {
    const double dt_s = t_s - torque_sample_t_s_;
    const double alpha = dt_s > 0.0 ? 1.0 - std::exp(-dt_s / options_.torque_time_constant_s) : 0.0;
    torque_actual_permille_ += alpha * (target_permille - torque_actual_permille_);
  } else {
    torque_actual_permille_ = options_.torque_time_constant_s > 0.0 ? 0.0 : target_permille;
  }
  torque_sampled_ = true;
  torque_sample_t_s_ = t_s;
  od_.set(co::kObjTorqueActual, 0, static_cast<std::int16_t>(std::lround(torque_actual_permille_)));
  if (nmt_.state() != co::NmtState::kOperational) return;
  // The late-answer option: on the chosen SYNCs every TPDO carries what was sampled late_by_syncs SYNCs
  // earlier (the drive answers late, as a loaded drive or bus does).
  const std::uint32_t by = std::clamp<std::uint32_t>(options_.late_by_syncs, 1U, kMaxLateSyncs);
  const bool late =
      options_.late_every_syncs > 0 && previous_count_ >= by &&
      counters_.syncs % options_.late_every_syncs == options_.late_phase_syncs % options_.late_every_syncs;
  for (std::size_t p = 0; p < kPdos; ++p) {
    const hal::CanFrame now = build_tpdo(p);
    const hal::CanFrame sent = late ? previous_[p][by - 1] : now;
    for (std::size_t i = kMaxLateSyncs - 1; i > 0; --i) previous_[p][i] = previous_[p][i - 1];
    previous_[p][0] = now;
    if (!pdo_valid(idx(co::kObjTpdo1Comm, p))) continue;
    out.push_back(sent);
    if (p == 0) {
      ++counters_.tpdos;
    } else {
      ++counters_.tpdos_other;
    }
    if (late && p == 0) ++counters_.late_answers;
  }
  if (previous_count_ < kMaxLateSyncs) ++previous_count_;
}

}  // namespace wmr::sim::drivers
