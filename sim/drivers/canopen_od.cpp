#include "sim/drivers/canopen_od.hpp"

#include <algorithm>
#include <cstdio>

#include "hal/protocol/canopen.hpp"

namespace wmr::sim::drivers {

namespace co = hal::canopen;

std::uint8_t size_of(OdType t) {
  switch (t) {
    case OdType::kU8:
    case OdType::kI8:
      return 1;
    case OdType::kU16:
    case OdType::kI16:
      return 2;
    case OdType::kU32:
    case OdType::kI32:
      return 4;
  }
  return 4;
}

bool is_signed(OdType t) { return t == OdType::kI8 || t == OdType::kI16 || t == OdType::kI32; }

std::uint16_t eds_data_type(OdType t) {
  switch (t) {
    case OdType::kI8:
      return 0x0002;
    case OdType::kI16:
      return 0x0003;
    case OdType::kI32:
      return 0x0004;
    case OdType::kU8:
      return 0x0005;
    case OdType::kU16:
      return 0x0006;
    case OdType::kU32:
      return 0x0007;
  }
  return 0x0007;
}

const char* eds_access(OdAccess a) {
  switch (a) {
    case OdAccess::kRo:
      return "ro";
    case OdAccess::kRw:
      return "rw";
    case OdAccess::kConst:
      return "const";
  }
  return "ro";
}

namespace {
// The raw little-endian bits of a value as an integer of type t (sign-extended for signed types).
std::int64_t from_raw(OdType t, std::uint32_t raw) {
  switch (t) {
    case OdType::kU8:
      return raw & 0xFFU;
    case OdType::kI8:
      return static_cast<std::int8_t>(raw & 0xFFU);
    case OdType::kU16:
      return raw & 0xFFFFU;
    case OdType::kI16:
      return static_cast<std::int16_t>(raw & 0xFFFFU);
    case OdType::kU32:
      return raw;
    case OdType::kI32:
      return static_cast<std::int32_t>(raw);
  }
  return raw;
}
}  // namespace

void ObjectDictionary::add(const OdEntry& e) {
  OdEntry c = e;
  c.default_value = e.value;
  entries_.push_back(c);
  std::sort(entries_.begin(), entries_.end(),
            [](const OdEntry& a, const OdEntry& b) { return a.index != b.index ? a.index < b.index : a.sub < b.sub; });
}

OdEntry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) {
  for (OdEntry& e : entries_) {
    if (e.index == index && e.sub == sub) return &e;
  }
  return nullptr;
}
const OdEntry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) const {
  for (const OdEntry& e : entries_) {
    if (e.index == index && e.sub == sub) return &e;
  }
  return nullptr;
}
bool ObjectDictionary::has_index(std::uint16_t index) const {
  return std::any_of(entries_.begin(), entries_.end(), [index](const OdEntry& e) { return e.index == index; });
}
std::int64_t ObjectDictionary::get(std::uint16_t index, std::uint8_t sub) const {
  const OdEntry* e = find(index, sub);
  return e != nullptr ? e->value : 0;
}
void ObjectDictionary::set(std::uint16_t index, std::uint8_t sub, std::int64_t value) {
  if (OdEntry* e = find(index, sub)) e->value = value;
}
void ObjectDictionary::reset_range(std::uint16_t lo, std::uint16_t hi) {
  for (OdEntry& e : entries_) {
    if (e.index >= lo && e.index <= hi) e.value = e.default_value;
  }
}

std::uint32_t ObjectDictionary::write(std::uint16_t index, std::uint8_t sub, std::uint32_t raw, std::uint8_t size_bytes,
                                      bool check_size) {
  OdEntry* e = find(index, sub);
  if (e == nullptr) return has_index(index) ? co::kAbortNoSubindex : co::kAbortNoObject;
  if (e->access != OdAccess::kRw) return co::kAbortReadOnly;
  if (check_size && size_bytes != 0 && size_bytes != size_of(e->type)) return co::kAbortLength;
  const std::int64_t v = from_raw(e->type, raw);
  if (write_hook_) {
    const std::uint32_t code = write_hook_(index, sub, v);
    if (code != 0) return code;
  }
  e->value = v;
  if (written_hook_) written_hook_(index, sub);
  return 0;
}

std::string ObjectDictionary::dump() const {
  std::string s;
  char line[256];
  for (const OdEntry& e : entries_) {
    std::snprintf(line, sizeof line, "0x%04X\t%u\t0x%04X\t%s\t%d\t%lld\t%s\t%s\n", e.index, e.sub,
                  eds_data_type(e.type), eds_access(e.access), e.pdo_mappable ? 1 : 0,
                  static_cast<long long>(e.default_value), e.name.c_str(), e.object_name.c_str());
    s += line;
  }
  return s;
}

hal::CanFrame SdoServer::abort(std::uint16_t index, std::uint8_t sub, std::uint32_t code) {
  ++counters_.aborts;
  hal::CanFrame f = co::std_frame(co::kCobSdoTxBase + node_, 8);
  f.data[0] = co::kSdoAbort;
  f.data[1] = static_cast<std::uint8_t>(index & 0xFFU);
  f.data[2] = static_cast<std::uint8_t>(index >> 8U);
  f.data[3] = sub;
  co::put_le32(f, 4, code);
  return f;
}

std::optional<hal::CanFrame> SdoServer::handle(const hal::CanFrame& req) {
  if (req.extended || req.rtr || req.error || req.id != co::kCobSdoRxBase + node_) return std::nullopt;
  if (req.dlc != 8) return std::nullopt;  // CiA 301: SDO frames are 8 bytes; a short one is ignored
  const std::uint16_t index = co::sdo_index(req);
  const std::uint8_t sub = co::sdo_subindex(req);
  const std::uint8_t cs = req.data[0];
  if (inject_.active && inject_.index == index && inject_.sub == sub) {
    inject_.active = false;  // once
    return abort(index, sub, inject_.code);
  }
  const unsigned ccs = cs >> 5U;
  if (ccs == 1U) {  // initiate download
    const bool expedited = (cs & 0x02U) != 0;
    const bool size_indicated = (cs & 0x01U) != 0;
    if (!expedited) return abort(index, sub, co::kAbortCommandSpecifier);
    const auto size = static_cast<std::uint8_t>(size_indicated ? 4U - ((cs >> 2U) & 0x03U) : 0U);
    ++counters_.downloads;
    const std::uint32_t code = od_.write(index, sub, co::le32(req, 4), size);
    if (code != 0) return abort(index, sub, code);
    hal::CanFrame f = co::std_frame(co::kCobSdoTxBase + node_, 8);
    f.data[0] = co::kSdoDownloadResponse;
    f.data[1] = req.data[1];
    f.data[2] = req.data[2];
    f.data[3] = sub;
    return f;
  }
  if (ccs == 2U) {  // initiate upload
    const OdEntry* e = od_.find(index, sub);
    if (e == nullptr) return abort(index, sub, od_.has_index(index) ? co::kAbortNoSubindex : co::kAbortNoObject);
    ++counters_.uploads;
    const std::uint8_t n = size_of(e->type);
    hal::CanFrame f = co::std_frame(co::kCobSdoTxBase + node_, 8);
    f.data[0] = static_cast<std::uint8_t>(0x43U | ((4U - n) << 2U));
    f.data[1] = req.data[1];
    f.data[2] = req.data[2];
    f.data[3] = sub;
    const auto raw = static_cast<std::uint32_t>(static_cast<std::uint64_t>(e->value) & 0xFFFFFFFFULL);
    co::put_le32(f, 4, n == 4 ? raw : raw & ((1U << (8U * n)) - 1U));
    return f;
  }
  if (ccs == 4U) return std::nullopt;  // an abort from the client: nothing to answer
  return abort(index, sub, co::kAbortCommandSpecifier);
}

}  // namespace wmr::sim::drivers
