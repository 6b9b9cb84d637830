// The object dictionary of an emulated CANopen device and its SDO server (CiA 301 7.2.4, expedited transfers
// only: every object here is at most 4 bytes). Host-only (sim/): the standard library is allowed.
//
//   ObjectDictionary od;
//   od.add({0x1017, 0, "Producer heartbeat time", Type::kU16, Access::kRw, 0});
//   SdoServer sdo(node_id, od);
//   std::optional<CanFrame> response = sdo.handle(request);   // download/upload/abort like a real server
//
// Aborts (CiA 301 Table 22): 0x06020000 object does not exist, 0x06090011 subindex does not exist,
// 0x06010002 write to a read-only object, 0x06070010 data length does not match, 0x05040001 unknown command
// specifier (segmented/block transfers: not supported, aborted), and whatever the owner's write hook returns
// (0x06090030 value range exceeded, 0x08000022 wrong device state, 0x06040041/42 PDO mapping errors).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hal/can/can_frame.hpp"

namespace wmr::sim::drivers {

enum class OdType : std::uint8_t { kU8, kI8, kU16, kI16, kU32, kI32 };
enum class OdAccess : std::uint8_t { kRo, kRw, kConst };

[[nodiscard]] std::uint8_t size_of(OdType t);
[[nodiscard]] bool is_signed(OdType t);
// CiA 306 DataType numbers (0x0005 UNSIGNED8 ...).
[[nodiscard]] std::uint16_t eds_data_type(OdType t);
[[nodiscard]] const char* eds_access(OdAccess a);

struct OdEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::string name;
  OdType type = OdType::kU8;
  OdAccess access = OdAccess::kRo;
  std::int64_t value = 0;  // as an integer of the entry's type (sign-extended for signed types)
  bool pdo_mappable = false;
  std::int64_t default_value = 0;
  std::string object_name;  // name of the whole object (records / arrays: sub 0's owner); empty = name
};

class ObjectDictionary {
 public:
  // A write hook may refuse (returns an SDO abort code) or accept (0) a write of value to (index, sub); it
  // runs before the value is stored. on_written runs after.
  using WriteHook = std::function<std::uint32_t(std::uint16_t index, std::uint8_t sub, std::int64_t value)>;
  using WrittenHook = std::function<void(std::uint16_t index, std::uint8_t sub)>;

  void add(const OdEntry& e);
  [[nodiscard]] OdEntry* find(std::uint16_t index, std::uint8_t sub);
  [[nodiscard]] const OdEntry* find(std::uint16_t index, std::uint8_t sub) const;
  [[nodiscard]] bool has_index(std::uint16_t index) const;
  [[nodiscard]] std::int64_t get(std::uint16_t index, std::uint8_t sub) const;  // 0 when missing
  void set(std::uint16_t index, std::uint8_t sub, std::int64_t value);          // internal (no checks)
  // Every entry back to its default for index in [lo, hi] (NMT reset communication: 0x1000-0x1FFF).
  void reset_range(std::uint16_t lo, std::uint16_t hi);
  [[nodiscard]] const std::vector<OdEntry>& entries() const { return entries_; }

  void set_write_hook(WriteHook h) { write_hook_ = std::move(h); }
  void set_written_hook(WrittenHook h) { written_hook_ = std::move(h); }

  // A write through the SDO server (or a PDO): access, size and the owner's hook checked; 0 = done.
  [[nodiscard]] std::uint32_t write(std::uint16_t index, std::uint8_t sub, std::uint32_t raw, std::uint8_t size_bytes,
                                    bool check_size = true);
  // One line per entry, tab-separated: index (0xIIII), subindex, CiA 306 DataType (0xTTTT), access (ro/rw/const),
  // PDO mappable (0/1), default value (decimal), name, object name (records/arrays; empty otherwise).
  // wmr-emulator --dump-od prints it; tests/cia402/eds_check.py compares it with the EDS.
  [[nodiscard]] std::string dump() const;

 private:
  std::vector<OdEntry> entries_;
  WriteHook write_hook_;
  WrittenHook written_hook_;
};

// Injected SDO abort: the first request to (index, sub) is answered with code (emulator option).
struct SdoAbortInjection {
  bool active = false;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t code = 0;
};

struct SdoCounters {
  std::uint64_t downloads = 0;
  std::uint64_t uploads = 0;
  std::uint64_t aborts = 0;
};

class SdoServer {
 public:
  SdoServer(std::uint8_t node_id, ObjectDictionary& od) : node_(node_id), od_(od) {}
  void inject_abort(const SdoAbortInjection& a) { inject_ = a; }
  // The response to a request on 0x600+n (nullopt: not a request for this server, or a malformed frame).
  [[nodiscard]] std::optional<hal::CanFrame> handle(const hal::CanFrame& request);
  [[nodiscard]] const SdoCounters& counters() const { return counters_; }

 private:
  [[nodiscard]] hal::CanFrame abort(std::uint16_t index, std::uint8_t sub, std::uint32_t code);
  std::uint8_t node_;
  ObjectDictionary& od_;
  SdoAbortInjection inject_{};
  SdoCounters counters_{};
};

}  // namespace wmr::sim::drivers
