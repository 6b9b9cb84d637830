// msgpack subset for the python-can udp_multicast wire format (see udp_wire.hpp). Format reference:
// the msgpack specification (format bytes 0x00-0xff: fixint/fixmap/fixarray/fixstr, nil, bool, bin, ext,
// float, uint, int, str, array, map).
#include "hal/can/udp_wire.hpp"

#include <bit>
#include <cstring>
#include <string_view>

namespace wmr::hal::udp_wire {
namespace {

// ---- writer --------------------------------------------------------------------------------------------
class Writer {
 public:
  Writer(std::uint8_t* buf, std::size_t cap) : buf_(buf), cap_(cap) {}
  void byte(std::uint8_t b) {
    if (pos_ < cap_) {
      buf_[pos_] = b;
    } else {
      overflow_ = true;
    }
    ++pos_;
  }
  void be(std::uint64_t v, int bytes) {
    for (int i = bytes - 1; i >= 0; --i) byte(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void str(std::string_view s) {  // keys are < 32 bytes: fixstr
    byte(static_cast<std::uint8_t>(0xA0U | s.size()));
    for (char c : s) byte(static_cast<std::uint8_t>(c));
  }
  void boolean(bool b) { byte(b ? 0xC3 : 0xC2); }
  void uint(std::uint64_t v) {  // msgpack-python's smallest encoding of a non-negative int
    if (v < 0x80U) {
      byte(static_cast<std::uint8_t>(v));
    } else if (v <= 0xFFU) {
      byte(0xCC);
      be(v, 1);
    } else if (v <= 0xFFFFU) {
      byte(0xCD);
      be(v, 2);
    } else if (v <= 0xFFFFFFFFU) {
      byte(0xCE);
      be(v, 4);
    } else {
      byte(0xCF);
      be(v, 8);
    }
  }
  void float64(double d) {
    byte(0xCB);
    be(std::bit_cast<std::uint64_t>(d), 8);
  }
  void bin(const std::uint8_t* p, std::size_t n) {  // n <= 8: bin 8
    byte(0xC4);
    byte(static_cast<std::uint8_t>(n));
    for (std::size_t i = 0; i < n; ++i) byte(p[i]);
  }
  [[nodiscard]] std::size_t size() const { return overflow_ ? 0 : pos_; }

 private:
  std::uint8_t* buf_;
  std::size_t cap_;
  std::size_t pos_ = 0;
  bool overflow_ = false;
};

// ---- reader --------------------------------------------------------------------------------------------
enum class Kind : std::uint8_t { kNil, kBool, kInt, kFloat, kStr, kBin, kArray, kMap, kExt };

struct Value {
  Kind kind = Kind::kNil;
  bool b = false;
  bool negative = false;  // kInt: value is i (negative), else u
  std::uint64_t u = 0;
  std::int64_t i = 0;
  double f = 0.0;
  const std::uint8_t* ptr = nullptr;  // kStr / kBin payload
  std::size_t len = 0;                // payload bytes (str/bin/ext) or element count (array/map)
};

class Reader {
 public:
  Reader(const std::uint8_t* buf, std::size_t len) : buf_(buf), len_(len) {}

  [[nodiscard]] bool at_end() const { return pos_ == len_; }

  // Reads one value header; str/bin/ext payloads are consumed (ptr/len point at them), array/map
  // elements are not.
  bool next(Value& v) {
    std::uint8_t t = 0;
    if (!u8(t)) return false;
    v = Value{};
    if (t <= 0x7FU) return set_uint(v, t);
    if (t >= 0xE0U) return set_int(v, static_cast<std::int8_t>(t));
    if ((t & 0xF0U) == 0x80U) return set_count(v, Kind::kMap, t & 0x0FU);
    if ((t & 0xF0U) == 0x90U) return set_count(v, Kind::kArray, t & 0x0FU);
    if ((t & 0xE0U) == 0xA0U) return payload(v, Kind::kStr, t & 0x1FU);
    std::uint64_t n = 0;
    switch (t) {
      case 0xC0:
        v.kind = Kind::kNil;
        return true;
      case 0xC2:
        v.kind = Kind::kBool;
        v.b = false;
        return true;
      case 0xC3:
        v.kind = Kind::kBool;
        v.b = true;
        return true;
      case 0xC4:
        return be(n, 1) && payload(v, Kind::kBin, n);
      case 0xC5:
        return be(n, 2) && payload(v, Kind::kBin, n);
      case 0xC6:
        return be(n, 4) && payload(v, Kind::kBin, n);
      case 0xC7:
        return be(n, 1) && payload(v, Kind::kExt, n + 1);
      case 0xC8:
        return be(n, 2) && payload(v, Kind::kExt, n + 1);
      case 0xC9:
        return be(n, 4) && payload(v, Kind::kExt, n + 1);
      case 0xCA: {
        if (!be(n, 4)) return false;
        v.kind = Kind::kFloat;
        v.f = static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(n)));
        return true;
      }
      case 0xCB: {
        if (!be(n, 8)) return false;
        v.kind = Kind::kFloat;
        v.f = std::bit_cast<double>(n);
        return true;
      }
      case 0xCC:
        return be(n, 1) && set_uint(v, n);
      case 0xCD:
        return be(n, 2) && set_uint(v, n);
      case 0xCE:
        return be(n, 4) && set_uint(v, n);
      case 0xCF:
        return be(n, 8) && set_uint(v, n);
      case 0xD0:
        return be(n, 1) && set_int(v, static_cast<std::int8_t>(n));
      case 0xD1:
        return be(n, 2) && set_int(v, static_cast<std::int16_t>(n));
      case 0xD2:
        return be(n, 4) && set_int(v, static_cast<std::int32_t>(n));
      case 0xD3:
        return be(n, 8) && set_int(v, static_cast<std::int64_t>(n));
      case 0xD4:
        return payload(v, Kind::kExt, 2);
      case 0xD5:
        return payload(v, Kind::kExt, 3);
      case 0xD6:
        return payload(v, Kind::kExt, 5);
      case 0xD7:
        return payload(v, Kind::kExt, 9);
      case 0xD8:
        return payload(v, Kind::kExt, 17);
      case 0xD9:
        return be(n, 1) && payload(v, Kind::kStr, n);
      case 0xDA:
        return be(n, 2) && payload(v, Kind::kStr, n);
      case 0xDB:
        return be(n, 4) && payload(v, Kind::kStr, n);
      case 0xDC:
        return be(n, 2) && set_count(v, Kind::kArray, n);
      case 0xDD:
        return be(n, 4) && set_count(v, Kind::kArray, n);
      case 0xDE:
        return be(n, 2) && set_count(v, Kind::kMap, n);
      case 0xDF:
        return be(n, 4) && set_count(v, Kind::kMap, n);
      default:
        return false;  // 0xC1 is never used
    }
  }

  // Skips the elements of an array/map whose header was just read (recursively, bounded depth).
  bool skip_children(const Value& v, int depth) {
    if (v.kind != Kind::kArray && v.kind != Kind::kMap) return true;
    if (depth >= kMaxDepth) return false;
    const std::uint64_t n = v.kind == Kind::kMap ? 2U * v.len : v.len;
    for (std::uint64_t k = 0; k < n; ++k) {
      Value c;
      if (!next(c) || !skip_children(c, depth + 1)) return false;
    }
    return true;
  }

 private:
  bool u8(std::uint8_t& b) {
    if (pos_ >= len_) return false;
    b = buf_[pos_++];
    return true;
  }
  bool be(std::uint64_t& v, int bytes) {
    if (len_ - pos_ < static_cast<std::size_t>(bytes)) return false;
    v = 0;
    for (int k = 0; k < bytes; ++k) v = (v << 8U) | buf_[pos_++];
    return true;
  }
  bool payload(Value& v, Kind k, std::uint64_t n) {
    if (n > len_ - pos_) return false;
    v.kind = k;
    v.ptr = buf_ + pos_;
    v.len = static_cast<std::size_t>(n);
    pos_ += v.len;
    return true;
  }
  // An element count can never exceed the bytes left (each element is at least one byte).
  bool set_count(Value& v, Kind k, std::uint64_t n) {
    const std::uint64_t min_bytes = k == Kind::kMap ? 2U * n : n;
    if (min_bytes > len_ - pos_) return false;
    v.kind = k;
    v.len = static_cast<std::size_t>(n);
    return true;
  }
  static bool set_uint(Value& v, std::uint64_t u) {
    v.kind = Kind::kInt;
    v.u = u;
    return true;
  }
  static bool set_int(Value& v, std::int64_t i) {
    v.kind = Kind::kInt;
    if (i >= 0) {
      v.u = static_cast<std::uint64_t>(i);
    } else {
      v.negative = true;
      v.i = i;
    }
    return true;
  }

  const std::uint8_t* buf_;
  std::size_t len_;
  std::size_t pos_ = 0;
};

bool key_is(const Value& k, std::string_view name) {
  return k.len == name.size() && std::memcmp(k.ptr, name.data(), name.size()) == 0;
}

// python-can stores bool fields with bool(); msgpack from python gives true/false, ints are tolerated.
bool as_bool(const Value& v, bool& out) {
  if (v.kind == Kind::kBool) {
    out = v.b;
    return true;
  }
  if (v.kind == Kind::kInt && !v.negative && v.u <= 1U) {
    out = v.u == 1U;
    return true;
  }
  return false;
}

}  // namespace

std::size_t encode(const CanFrame& f, double timestamp_s, std::uint8_t* buf, std::size_t cap) {
  if (!f.valid() || buf == nullptr) return 0;
  Writer w(buf, cap);
  constexpr std::uint8_t kFixMap11 = 0x80U | 11U;
  w.byte(kFixMap11);
  w.str("timestamp");
  w.float64(timestamp_s);
  w.str("arbitration_id");
  w.uint(f.id);
  w.str("is_extended_id");
  w.boolean(f.extended);
  w.str("is_remote_frame");
  w.boolean(f.rtr);
  w.str("is_error_frame");
  w.boolean(f.error);
  w.str("channel");
  w.byte(0xC0);  // None
  w.str("dlc");
  w.uint(f.dlc);
  w.str("data");
  w.bin(f.data.data(), f.rtr ? 0U : f.dlc);  // remote frames carry no data (can.Message check)
  w.str("is_fd");
  w.boolean(false);
  w.str("bitrate_switch");
  w.boolean(false);
  w.str("error_state_indicator");
  w.boolean(false);
  return w.size();
}

WireStatus decode(const std::uint8_t* buf, std::size_t len, CanFrame& out) {
  if (buf == nullptr) return WireStatus::kMalformed;
  Reader r(buf, len);
  Value map;
  if (!r.next(map) || map.kind != Kind::kMap) return WireStatus::kMalformed;

  // python-can Message defaults.
  bool have_id = false;
  std::uint64_t id = 0;
  bool extended = true;
  bool rtr = false;
  bool error = false;
  bool fd = false;
  bool brs = false;
  bool esi = false;
  bool have_dlc = false;
  std::uint64_t dlc = 0;
  std::array<std::uint8_t, CanFrame::kMaxDlc> data{};
  std::size_t data_len = 0;
  bool data_too_long = false;

  for (std::size_t e = 0; e < map.len; ++e) {
    Value k;
    Value v;
    if (!r.next(k) || k.kind != Kind::kStr) return WireStatus::kMalformed;
    if (!r.next(v)) return WireStatus::kMalformed;
    bool ok = true;
    if (key_is(k, "arbitration_id")) {
      ok = v.kind == Kind::kInt && !v.negative;
      id = v.u;
      have_id = ok;
    } else if (key_is(k, "is_extended_id")) {
      ok = as_bool(v, extended);
    } else if (key_is(k, "is_remote_frame")) {
      ok = as_bool(v, rtr);
    } else if (key_is(k, "is_error_frame")) {
      ok = as_bool(v, error);
    } else if (key_is(k, "is_fd")) {
      ok = as_bool(v, fd);
    } else if (key_is(k, "bitrate_switch")) {
      ok = as_bool(v, brs);
    } else if (key_is(k, "error_state_indicator")) {
      ok = as_bool(v, esi);
    } else if (key_is(k, "dlc")) {
      ok = v.kind == Kind::kInt && !v.negative;
      dlc = v.u;
      have_dlc = ok;
    } else if (key_is(k, "data")) {
      data = {};
      data_len = 0;
      data_too_long = false;
      if (v.kind == Kind::kBin) {
        data_too_long = v.len > CanFrame::kMaxDlc;
        data_len = v.len;
        for (std::size_t b = 0; b < v.len && b < CanFrame::kMaxDlc; ++b) data[b] = v.ptr[b];
      } else if (v.kind == Kind::kArray) {
        data_len = v.len;
        data_too_long = v.len > CanFrame::kMaxDlc;
        for (std::size_t b = 0; b < v.len && ok; ++b) {
          Value x;
          ok = r.next(x) && x.kind == Kind::kInt && !x.negative && x.u <= 0xFFU;
          if (ok && b < CanFrame::kMaxDlc) data[b] = static_cast<std::uint8_t>(x.u);
        }
      } else if (v.kind == Kind::kNil) {
        data_len = 0;  // Message(data=None) is empty
      } else {
        ok = false;
      }
    } else if (key_is(k, "timestamp")) {
      ok = v.kind == Kind::kFloat || v.kind == Kind::kInt;  // replaced by the receive time
      // NOLINTNEXTLINE(bugprone-branch-clone): the same skip as an unknown key, named for the reader
    } else if (key_is(k, "channel")) {
      ok = r.skip_children(v, 1);  // None, a str or an int: informational
    } else {
      ok = r.skip_children(v, 1);  // unknown key (e.g. is_rx): tolerated and skipped
    }
    if (!ok) return WireStatus::kMalformed;
  }
  if (!r.at_end()) return WireStatus::kMalformed;  // msgpack.unpackb raises ExtraData
  if (!have_id) return WireStatus::kMalformed;

  if (fd || brs || esi) return WireStatus::kUnsupported;
  if (!have_dlc) dlc = data_len;  // Message(dlc=None) takes len(data)
  if (rtr && error) return WireStatus::kInvalid;
  if (id >= (extended ? 0x20000000U : 0x800U)) return WireStatus::kInvalid;
  if (dlc > CanFrame::kMaxDlc || data_too_long) return WireStatus::kInvalid;
  if (rtr ? data_len != 0 : dlc != data_len) return WireStatus::kInvalid;

  CanFrame f;
  f.id = static_cast<std::uint32_t>(id);
  f.extended = extended;
  f.rtr = rtr;
  f.error = error;
  f.dlc = static_cast<std::uint8_t>(dlc);
  f.data = data;
  out = f;
  return WireStatus::kOk;
}

}  // namespace wmr::hal::udp_wire
