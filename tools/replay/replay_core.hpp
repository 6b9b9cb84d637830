// Replay engine behind wmr-replay: log frames -> buses on absolute deadlines (see wmr_replay.cpp for
// the command line). The clock is injected (Scheduler) so tests run it on virtual time.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "hal/can/can_bus.hpp"
#include "tools/canlog/canlog.hpp"

namespace wmr::tools::replay {

// ID[:MASK] (hex): passes frames with (id & mask) == (ID & mask). Without MASK: the exact id.
struct IdFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0x1FFFFFFFU;
  [[nodiscard]] bool matches(const hal::CanFrame& f) const { return (f.id & mask) == (id & mask); }
};
[[nodiscard]] bool parse_filter(const std::string& text, IdFilter& out);

// The replay guard: which drives a real bus may carry (wmr-replay --driver-profile; default: any).
enum class GuardProfile : std::uint8_t { kAny, kNative, kVesc, kCia402 };
[[nodiscard]] bool parse_guard_profile(const std::string& text, GuardProfile& out);

// What a frame can do to a drive of the profile (move it, re-arm it or reconfigure it), as a name for the
// withheld list; nullptr if nothing (telemetry, statuses, poses, EStop). The profile decides: a frame whose
// classify_any() role (firmware/drivers/driver_profile.hpp FrameClass) is a command or a reconfiguration
// for a drive of that profile with any ids. Per profile (the profile headers have the full rules):
//   native (hal/protocol/wmr.dbc): MotorCommandR/L 0x201/0x202, EStopReset 0x002.
//   vesc (29-bit id = packet << 8 | controller id; packet ids of the VESC firmware, vedderb/bldc
//     datatypes.h CAN_PACKET_ID): every packet except what a VESC sends (STATUS 9, STATUS_2..5 14/15/16/27,
//     STATUS_6 58, PONG 18): SET_DUTY, SET_CURRENT, ..., configuration writes, buffer commands, SHUTDOWN.
//   cia402 (CiA 301 predefined connection set, node n = 1..127): NMT 0x000, SYNC 0x080 (it makes
//     synchronous RPDOs act), RPDO1-4 0x200/0x300/0x400/0x500 + n, SDO requests 0x600 + n, NMT error
//     control (heartbeat) 0x700 + n (a forged one keeps a dead master's drive enabled), LSS master 0x7E5.
// kAny: the union of the three.
[[nodiscard]] const char* actuation_kind(const hal::CanFrame& f, GuardProfile p);
// The previous interface: native-or-any is kAny.
[[nodiscard]] bool is_actuation_frame(const hal::CanFrame& f);
// withheld_by_id keys: the id, with kExtendedKeyBit for a 29-bit one.
inline constexpr std::uint32_t kExtendedKeyBit = 0x80000000U;
[[nodiscard]] const char* actuation_name(std::uint32_t key, GuardProfile p = GuardProfile::kAny);

struct ReplayOptions {
  bool ignore_timestamps = false;           // send back to back
  double speed = 1.0;                       // log seconds per wall second
  std::uint64_t loops = 1;                  // 0 = forever
  double skip_gaps_s = -1.0;                // >= 0: gaps longer than this are shortened to it ...
  double skip_gap_to_s = -1.0;              // ... or, when >= 0, to this (canplayer -s: 0, sent at once)
  std::int64_t granularity_ns = 0;          // > 0: deadlines rounded up to multiples of it (canplayer -g)
  std::vector<IdFilter> filters;            // non-empty: only matching frames
  std::vector<IdFilter> excludes;           // matching frames are not sent
  bool allow_actuation = false;             // send actuation frames to actuating outputs too
  GuardProfile guard = GuardProfile::kAny;  // whose actuation frames are withheld
  std::int64_t start_lead_ns = 20'000'000;  // first deadline this long after the start
  // --loop: a pass lasts at least this long (wall clock), so a one-frame or one-timestamp log repeated
  // forever sends kMinPassPeriodNs apart instead of spinning.
  std::int64_t min_pass_period_ns = 1'000'000;
};

struct ReplayOutput {
  std::string spec;
  hal::CanBus* bus = nullptr;
  bool actuating = false;  // may reach real drivers: actuation frames withheld unless allowed
};

// Interface routing: frames recorded on `iface` go to outputs[output]; others to default_output
// (-1: not sent).
struct Route {
  std::string iface;
  int output = -1;
};

class Scheduler {
 public:
  virtual ~Scheduler() = default;
  [[nodiscard]] virtual std::int64_t now_ns() = 0;
  virtual void sleep_until(std::int64_t deadline_ns) = 0;  // absolute, same clock as now_ns()
  virtual void back_off() = 0;                             // short pause after kWouldBlock
};

// CLOCK_MONOTONIC + clock_nanosleep(TIMER_ABSTIME); wakes early only when `stop` is set.
class MonotonicScheduler final : public Scheduler {
 public:
  explicit MonotonicScheduler(const std::atomic<bool>& stop) : stop_(stop) {}
  [[nodiscard]] std::int64_t now_ns() override;
  void sleep_until(std::int64_t deadline_ns) override;
  void back_off() override;

 private:
  const std::atomic<bool>& stop_;
};

struct WithheldFrame {
  std::size_t line = 0;
  std::string text;    // the candump line
  std::string output;  // the bus it was withheld from
};

struct ReplayStats {
  std::uint64_t sent = 0;
  std::uint64_t dropped = 0;      // given up after kWouldBlock retries
  std::uint64_t send_errors = 0;  // kError from the bus
  std::uint64_t filtered = 0;
  std::uint64_t unrouted = 0;
  std::uint64_t withheld = 0;
  std::map<std::uint32_t, std::uint64_t> withheld_by_id;
  std::vector<WithheldFrame> withheld_first;  // the first kWithheldListed ones
  // send time - deadline of timed frames: a bounded uniform sample (memory O(1) in the log length) and
  // the exact count and maximum.
  std::vector<std::int64_t> late_ns;
  std::uint64_t late_count = 0;
  std::int64_t late_max_ns = 0;
  static constexpr std::size_t kLateSamples = 1U << 16;
  bool parse_failed = false;
  static constexpr std::size_t kWithheldListed = 10;
};

// Plays the log (rewinding it for each loop) and returns what happened. Stops early when `stop` is set.
// `verbose`: every sent frame is echoed there as a candump line (nullptr: quiet).
[[nodiscard]] ReplayStats run_replay(canlog::LogReader& reader, const ReplayOptions& options,
                                     std::vector<ReplayOutput>& outputs, const std::vector<Route>& routes,
                                     int default_output, Scheduler& scheduler, const std::atomic<bool>& stop,
                                     std::FILE* verbose = nullptr);

}  // namespace wmr::tools::replay
