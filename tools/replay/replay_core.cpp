// See replay_core.hpp.
#include "tools/replay/replay_core.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>

#include "firmware/drivers/cia402_profile.hpp"
#include "firmware/drivers/native_profile.hpp"
#include "firmware/drivers/vesc_profile.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace wmr::tools::replay {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kRetrySleepNs = 100'000;  // back-off after kWouldBlock
constexpr int kMaxSendRetries = 200;             // then the frame is given up (~20 ms)

timespec to_timespec(std::int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

}  // namespace

bool parse_filter(const std::string& s, IdFilter& out) {
  char* end = nullptr;
  errno = 0;
  const unsigned long id = std::strtoul(s.c_str(), &end, 16);
  if (end == s.c_str() || errno != 0 || id > 0x1FFFFFFFUL) return false;
  out.id = static_cast<std::uint32_t>(id);
  out.mask = 0x1FFFFFFFU;
  if (*end == ':') {
    const char* m = end + 1;
    const unsigned long mask = std::strtoul(m, &end, 16);
    if (end == m || mask > 0x1FFFFFFFUL) return false;
    out.mask = static_cast<std::uint32_t>(mask);
  }
  return *end == '\0';
}

bool parse_guard_profile(const std::string& text, GuardProfile& out) {
  if (text == "native") out = GuardProfile::kNative;
  else if (text == "vesc") out = GuardProfile::kVesc;
  else if (text == "cia402") out = GuardProfile::kCia402;
  else if (text == "any") out = GuardProfile::kAny;
  else return false;
  return true;
}

namespace {

// The profile's name of f when f can move, re-arm or reconfigure one of its drives (any ids), else nullptr.
template <typename Profile>
const char* actuating_name(const hal::CanFrame& f) {
  const drivers::FrameClass c = Profile::classify_any(f);
  return drivers::can_actuate(c.role) ? c.name : nullptr;
}

}  // namespace

const char* actuation_kind(const hal::CanFrame& f, GuardProfile p) {
  switch (p) {
    case GuardProfile::kNative:
      return actuating_name<drivers::NativeProfile>(f);
    case GuardProfile::kVesc:
      return actuating_name<drivers::VescProfile>(f);
    case GuardProfile::kCia402:
      return actuating_name<drivers::Cia402Profile>(f);
    case GuardProfile::kAny:
      break;
  }
  if (const char* k = actuating_name<drivers::NativeProfile>(f)) return k;
  if (const char* k = actuating_name<drivers::VescProfile>(f)) return k;
  return actuating_name<drivers::Cia402Profile>(f);
}

bool is_actuation_frame(const hal::CanFrame& f) { return actuation_kind(f, GuardProfile::kAny) != nullptr; }

const char* actuation_name(std::uint32_t key, GuardProfile p) {
  hal::CanFrame f{};
  f.extended = (key & kExtendedKeyBit) != 0U;
  f.id = key & ~kExtendedKeyBit;
  const char* k = actuation_kind(f, p);
  return k != nullptr ? k : "?";
}

std::int64_t MonotonicScheduler::now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

void MonotonicScheduler::sleep_until(std::int64_t deadline_ns) {
  const timespec ts = to_timespec(deadline_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (stop_.load()) return;
  }
}

void MonotonicScheduler::back_off() {
  const timespec ts = to_timespec(kRetrySleepNs);
  nanosleep(&ts, nullptr);
}

ReplayStats run_replay(canlog::LogReader& reader, const ReplayOptions& opt, std::vector<ReplayOutput>& outputs,
                       const std::vector<Route>& routes, int default_output, Scheduler& sched,
                       const std::atomic<bool>& stop, std::FILE* verbose) {
  ReplayStats st;
  auto route = [&](std::string_view iface) -> int {
    for (const Route& r : routes) {
      if (r.iface == iface) return r.output;
    }
    return default_output;
  };
  const std::int64_t gap_cap_ns = opt.skip_gaps_s >= 0.0 ? static_cast<std::int64_t>(opt.skip_gaps_s * 1e9) : INT64_MAX;
  // canplayer -s: a gap longer than the threshold is cut to skip_gap_to_s (0: the next frame at once).
  const std::int64_t gap_cut_ns =
      opt.skip_gap_to_s >= 0.0 ? static_cast<std::int64_t>(opt.skip_gap_to_s * 1e9) : gap_cap_ns;
  const double speed = opt.speed > 0.0 ? opt.speed : 1.0;
  const std::int64_t t_start = sched.now_ns() + opt.start_lead_ns;
  // deadline_k = t_start + pass_offset + (log time since the pass's first frame, long gaps shortened) / speed
  std::int64_t pass_offset_ns = 0;
  std::int64_t last_deadline_rel = 0;

  std::int64_t pass_start_rel = 0;                 // deadline (relative) of the current pass's first frame
  std::int64_t pass_wall_start = sched.now_ns();   // --ignore-timestamps: when the current pass began
  std::uint64_t late_rng = 0x9E3779B97F4A7C15ULL;  // reservoir sampling of late_ns (deterministic)
  for (std::uint64_t pass = 0; (opt.loops == 0 || pass < opt.loops) && !stop.load(); ++pass) {
    if (pass > 0) {
      reader.rewind();
      // The next pass starts right after the previous one's last frame, but never sooner than
      // min_pass_period_ns after the previous pass started (a zero-length log must not spin).
      pass_offset_ns = std::max(last_deadline_rel, pass_start_rel + opt.min_pass_period_ns);
      pass_start_rel = pass_offset_ns;
      if (opt.ignore_timestamps) {
        if (sched.now_ns() < pass_wall_start + opt.min_pass_period_ns) {
          sched.sleep_until(pass_wall_start + opt.min_pass_period_ns);
        }
        if (stop.load()) break;
        pass_wall_start = sched.now_ns();
      }
    }
    canlog::LogRecord rec;
    bool first = true;
    std::int64_t prev_log_ns = 0;
    std::int64_t log_elapsed_ns = 0;
    std::uint64_t frames_this_pass = 0;
    while (!stop.load() && reader.next(rec)) {
      ++frames_this_pass;
      if (first) {
        first = false;
      } else {
        std::int64_t gap = rec.time_ns - prev_log_ns;
        if (gap < 0) gap = 0;  // time going backwards: send at once, keep the log's order
        if (gap > gap_cap_ns) gap = gap_cut_ns;
        log_elapsed_ns += gap;
      }
      prev_log_ns = rec.time_ns;
      std::int64_t deadline_rel =
          pass_offset_ns + static_cast<std::int64_t>(static_cast<double>(log_elapsed_ns) / speed);
      if (opt.granularity_ns > 0) {
        // canplayer -g: it wakes every gap ms and sends what is due, so a frame goes out on the first wake-up
        // at or after its time: the deadline rounded up to the grid.
        deadline_rel = (deadline_rel + opt.granularity_ns - 1) / opt.granularity_ns * opt.granularity_ns;
      }
      last_deadline_rel = deadline_rel;

      const hal::CanFrame& f = rec.frame;
      if (!opt.filters.empty() &&
          std::none_of(opt.filters.begin(), opt.filters.end(), [&](const IdFilter& x) { return x.matches(f); })) {
        ++st.filtered;
        continue;
      }
      if (std::any_of(opt.excludes.begin(), opt.excludes.end(), [&](const IdFilter& x) { return x.matches(f); })) {
        ++st.filtered;
        continue;
      }
      const int out = route(rec.iface);
      if (out < 0 || static_cast<std::size_t>(out) >= outputs.size()) {
        ++st.unrouted;
        continue;
      }
      ReplayOutput& o = outputs[static_cast<std::size_t>(out)];
      if (o.actuating && !opt.allow_actuation && actuation_kind(f, opt.guard) != nullptr) {
        if (st.withheld_first.size() < ReplayStats::kWithheldListed) {
          char line[canlog::kMaxLineChars];
          const std::size_t n = canlog::format_candump_line(line, rec.time_ns, rec.iface, f);
          st.withheld_first.push_back({rec.line, std::string(line, n - 1), o.spec});
        }
        ++st.withheld;
        ++st.withheld_by_id[f.extended ? (f.id | kExtendedKeyBit) : f.id];
        continue;
      }

      std::int64_t deadline = 0;
      if (!opt.ignore_timestamps) {
        deadline = t_start + deadline_rel;
        sched.sleep_until(deadline);
        if (stop.load()) break;
      }
      hal::CanFrame out_frame = f;
      out_frame.timestamp_ns = 0;
      for (int tries = 0;; ++tries) {
        const hal::SendResult r = o.bus->send(out_frame);
        if (r == hal::SendResult::kOk) {
          ++st.sent;
          break;
        }
        if (r == hal::SendResult::kError) {
          ++st.send_errors;
          break;
        }
        if (tries >= kMaxSendRetries || stop.load()) {
          o.bus->note_dropped();
          ++st.dropped;
          break;
        }
        sched.back_off();
      }
      if (!opt.ignore_timestamps) {
        const std::int64_t late = sched.now_ns() - deadline;
        ++st.late_count;
        if (st.late_count == 1 || late > st.late_max_ns) st.late_max_ns = late;
        if (st.late_ns.size() < ReplayStats::kLateSamples) {
          st.late_ns.push_back(late);
        } else {
          late_rng ^= late_rng << 13U;
          late_rng ^= late_rng >> 7U;
          late_rng ^= late_rng << 17U;
          const std::uint64_t j = late_rng % st.late_count;
          if (j < ReplayStats::kLateSamples) st.late_ns[j] = late;
        }
      }
      if (verbose != nullptr) {
        char line[canlog::kMaxLineChars];
        const std::size_t n = canlog::format_candump_line(line, rec.time_ns, rec.iface, f);
        std::fwrite(line, 1, n, verbose);
      }
    }
    if (reader.failed()) {
      st.parse_failed = true;
      break;
    }
    if (frames_this_pass == 0) break;  // an empty log: --loop 0 must not spin
    if (opt.ignore_timestamps) last_deadline_rel = 0;
  }
  return st;
}

}  // namespace wmr::tools::replay
