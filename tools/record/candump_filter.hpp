// candump's filters (can-utils candump.c, its filter parsing in main(); the matching is the kernel's,
// net/can/af_can.c can_rcv_list_find() and can_rcv_filter()), for wmr-record:
//   ID:MASK   passes a frame when (can_id & MASK) == (ID & MASK)
//   ID~MASK   passes a frame when (can_id & MASK) != (ID & MASK)
//   j or J    join: a frame must pass every filter (CAN_RAW_JOIN_FILTERS), not any one
//   #ERRMASK  error frames: recorded when their class bits meet ERRMASK (CAN_RAW_ERR_FILTER)
// can_id carries the EFF (0x80000000) and RTR (0x40000000) flags as in SocketCAN. candump adds the EFF flag
// to ID, never to MASK, when ID is written with 8 characters ("When the can_id is 8 digits long the
// CAN_EFF_FLAG is set"); the ERR flag is cleared from MASK. The kernel then restricts a MASK that has EFF
// set to the 11-bit id and the flags when ID has no EFF flag ('SFF only'), and compares can_id & MASK
// with ID & MASK. So `40000000:40000000` passes every remote frame (ID becomes 0xC0000000, MASK stays
// 0x40000000) and `00000123:1FFFFFFF` passes the standard 0x123 as well as the extended one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace wmr::tools::record {

inline constexpr std::uint32_t kEffFlag = 0x80000000U;
inline constexpr std::uint32_t kRtrFlag = 0x40000000U;
inline constexpr std::uint32_t kErrFlag = 0x20000000U;
inline constexpr std::uint32_t kSffMask = 0x000007FFU;
inline constexpr std::uint32_t kErrMask = 0x1FFFFFFFU;

struct CandumpFilter {
  std::uint32_t id = 0;    // after the kernel's reduction: ID & MASK
  std::uint32_t mask = 0;  // after candump's and the kernel's adjustments
  bool invert = false;
  [[nodiscard]] bool passes(std::uint32_t can_id) const { return ((can_id & mask) == id) != invert; }
};

struct CandumpFilterSet {
  std::vector<CandumpFilter> filters;  // empty: every data/remote frame
  bool join = false;                   // all must pass (else any)
  std::uint32_t err_mask = 0;          // #ERRMASK given: error classes recorded
  bool err_mask_given = false;
  [[nodiscard]] bool passes(std::uint32_t can_id) const {
    if ((can_id & kErrFlag) != 0U) return !err_mask_given || (can_id & err_mask & kErrMask) != 0U;
    if (filters.empty()) return true;
    for (const CandumpFilter& f : filters) {
      if (f.passes(can_id) != join) return !join;  // any: the first pass; join: the first failure
    }
    return join;
  }
};

namespace detail {
inline bool parse_hex32(const std::string& t, std::uint32_t& out) {
  if (t.empty() || t.size() > 8) return false;
  std::uint32_t v = 0;
  for (const char c : t) {
    int d = -1;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
    if (d < 0) return false;
    v = (v << 4U) | static_cast<std::uint32_t>(d);
  }
  out = v;
  return true;
}
}  // namespace detail

// One comma-separated element of candump's <ifname>[,filter]* (or a --filter value); false if malformed
// (candump: "Error in filter option parsing"). Strict: hex digits only, at most 8 each.
[[nodiscard]] inline bool add_candump_filter(const std::string& text, CandumpFilterSet& set) {
  if (text == "j" || text == "J") {
    set.join = true;
    return true;
  }
  if (!text.empty() && text[0] == '#') {
    std::uint32_t m = 0;
    if (!detail::parse_hex32(text.substr(1), m)) return false;
    set.err_mask = m;
    set.err_mask_given = true;
    return true;
  }
  const std::size_t sep = text.find_first_of(":~");
  if (sep == std::string::npos) return false;
  const std::string id_text = text.substr(0, sep);
  CandumpFilter f;
  std::uint32_t id = 0, mask = 0;
  if (!detail::parse_hex32(id_text, id) || !detail::parse_hex32(text.substr(sep + 1), mask)) return false;
  f.invert = text[sep] == '~';
  mask &= ~kErrFlag;                        // candump
  if (id_text.size() == 8) id |= kEffFlag;  // candump: an 8-character can_id is 29-bit
  if ((mask & kEffFlag) != 0U && (id & kEffFlag) == 0U) mask &= (kSffMask | kEffFlag | kRtrFlag);  // kernel
  f.mask = mask;
  f.id = id & mask;  // kernel: the compare value
  set.filters.push_back(f);
  return true;
}

}  // namespace wmr::tools::record
