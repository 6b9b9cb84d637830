// wmr-replay: plays a candump -L log onto a bus.
//   wmr-replay LOG [IN=OUT ...] [--bus SPEC] [--ignore-timestamps] [--speed F] [--loop N]
//              [--skip-gaps S] [--filter ID[:MASK]]... [--exclude ID[:MASK]]... [--allow-actuation]
//              [--lenient] [--verbose] [--quiet]
// Timing: every frame has an absolute deadline on CLOCK_MONOTONIC,
//   deadline_k = start + offset_loop + (t_k - t_0 - shortened_gaps) / speed,
// and the sender sleeps with clock_nanosleep(TIMER_ABSTIME) until it: no error accumulates over long
// logs. --skip-gaps S shortens every gap longer than S seconds to S. --loop N plays the log N times
// (0 = forever), each pass starting right after the previous one's last frame.
// Interface mapping: IN=OUT sends the frames recorded on interface IN to bus OUT (a bus spec, or a
// bare SocketCAN interface name). With mappings, frames of unmapped interfaces go to --bus if given,
// else they are not sent (like canplayer).
// Safety: MotorCommand (0x201/0x202) and EStopReset (0x002) frames, the ones that make motors move,
// are withheld from buses that may reach real drivers (socketcan:) unless --allow-actuation is given;
// what was withheld is printed.
#include <signal.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "hal/protocol/wmr_protocol.hpp"
#include "tools/canlog/bus_open.hpp"
#include "tools/canlog/canlog.hpp"
#include "tools/replay/through_firmware.hpp"

namespace {

using wmr::hal::CanFrame;
namespace canlog = wmr::tools::canlog;
namespace proto = wmr::hal::protocol;

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kStartLeadNs = 20'000'000;      // first deadline this far after start-up
constexpr std::int64_t kRetrySleepNs = 100'000;        // back-off after kWouldBlock
constexpr int kMaxSendRetries = 200;                    // then the frame is given up (20 ms)
constexpr std::size_t kWithheldShown = 10;             // withheld frames listed one by one

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

void sleep_until(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (g_stop.load()) return;
  }
}

struct IdFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool matches(const CanFrame& f) const { return (f.id & mask) == (id & mask); }
};

bool parse_filter(const std::string& s, IdFilter& out) {
  char* end = nullptr;
  out.id = static_cast<std::uint32_t>(std::strtoul(s.c_str(), &end, 16));
  if (end == s.c_str()) return false;
  if (*end == ':') {
    const char* m = end + 1;
    out.mask = static_cast<std::uint32_t>(std::strtoul(m, &end, 16));
    if (end == m) return false;
  } else {
    out.mask = canlog::kErrFlag - 1U;  // exact id (all 29 bits)
  }
  return *end == '\0';
}

// Frames that make motors move or re-arm them (hal/protocol/wmr.dbc).
bool is_actuation_frame(const CanFrame& f) {
  if (f.extended || f.error || f.rtr) return false;
  return f.id == proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverRight) ||
         f.id == proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverLeft) || f.id == proto::kIdEStopReset;
}

const char* actuation_name(std::uint32_t id) {
  if (id == proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverRight)) return "MotorCommandR";
  if (id == proto::kIdMotorCommandBase + static_cast<std::uint32_t>(proto::NodeId::kDriverLeft)) return "MotorCommandL";
  if (id == proto::kIdEStopReset) return "EStopReset";
  return "?";
}

struct Output {
  std::string spec;
  std::unique_ptr<wmr::hal::CanBus> bus;
  bool actuating = false;
};

struct Options {
  std::string log_path;
  std::string bus_spec;
  std::vector<std::pair<std::string, std::string>> maps;  // IN -> OUT spec
  bool ignore_timestamps = false;
  double speed = 1.0;
  std::uint64_t loops = 1;  // 0 = forever
  double skip_gaps_s = -1.0;
  std::vector<IdFilter> filters;
  std::vector<IdFilter> excludes;
  bool allow_actuation = false;
  bool lenient = false;
  bool verbose = false;
  bool quiet = false;
  bool through_firmware = false;
};

[[noreturn]] void usage(int rc) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: wmr-replay LOG [IN=OUT ...] [--bus SPEC] [--ignore-timestamps] [--speed F]\n"
               "                  [--loop N] [--skip-gaps S] [--filter ID[:MASK]]... [--exclude ID[:MASK]]...\n"
               "                  [--allow-actuation] [--lenient] [--verbose] [--quiet]\n"
               "       wmr-replay --through-firmware LOG\n"
               "  SPEC: %s; OUT in IN=OUT is a SPEC or a bare SocketCAN interface.\n"
               "  IDs and masks are hex. --loop 0 repeats forever.\n",
               canlog::bus_spec_help());
  std::exit(rc);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-replay: %s needs a value\n", a.c_str());
        usage(2);
      }
      return argv[++i];
    };
    if (a == "--bus") o.bus_spec = val();
    else if (a == "--ignore-timestamps" || a == "-t") o.ignore_timestamps = true;
    else if (a == "--speed") o.speed = std::strtod(val().c_str(), nullptr);
    else if (a == "--loop") o.loops = std::strtoull(val().c_str(), nullptr, 10);
    else if (a == "--skip-gaps") o.skip_gaps_s = std::strtod(val().c_str(), nullptr);
    else if (a == "--filter" || a == "--exclude") {
      IdFilter f;
      const std::string v = val();
      if (!parse_filter(v, f)) {
        std::fprintf(stderr, "wmr-replay: bad id filter '%s' (expected hex ID or ID:MASK)\n", v.c_str());
        usage(2);
      }
      (a == "--filter" ? o.filters : o.excludes).push_back(f);
    } else if (a == "--allow-actuation") o.allow_actuation = true;
    else if (a == "--lenient") o.lenient = true;
    else if (a == "--verbose" || a == "-v") o.verbose = true;
    else if (a == "--quiet" || a == "-q") o.quiet = true;
    else if (a == "--through-firmware") o.through_firmware = true;
    else if (a == "-h" || a == "--help") usage(0);
    else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "wmr-replay: unknown option '%s'\n", a.c_str());
      usage(2);
    } else if (o.log_path.empty()) {
      o.log_path = a;
    } else {
      const std::size_t eq = a.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
        std::fprintf(stderr, "wmr-replay: bad interface mapping '%s' (expected IN=OUT)\n", a.c_str());
        usage(2);
      }
      std::string out = a.substr(eq + 1);
      if (out.find(':') == std::string::npos && out != "loopback") out = "socketcan:" + out;
      o.maps.emplace_back(a.substr(0, eq), out);
    }
  }
  if (o.log_path.empty()) usage(2);
  if (!o.through_firmware && o.bus_spec.empty() && o.maps.empty()) {
    std::fprintf(stderr, "wmr-replay: give --bus SPEC or IN=OUT mappings\n");
    usage(2);
  }
  if (!(o.speed > 0.0)) {
    std::fprintf(stderr, "wmr-replay: --speed must be > 0\n");
    usage(2);
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_args(argc, argv);
  if (opt.through_firmware) return wmr::tools::replay::run_through_firmware(opt.log_path, opt.lenient);

  canlog::LogReader reader;
  if (!reader.open(opt.log_path, opt.lenient)) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 1;
  }

  // Open every distinct output bus once.
  std::vector<Output> outputs;
  auto output_for_spec = [&](const std::string& spec) -> int {
    for (std::size_t i = 0; i < outputs.size(); ++i) {
      if (outputs[i].spec == spec) return static_cast<int>(i);
    }
    std::string err;
    Output o;
    o.spec = spec;
    o.bus = canlog::open_bus(spec, err);
    if (!o.bus) {
      std::fprintf(stderr, "wmr-replay: cannot open bus '%s': %s\n", spec.c_str(), err.c_str());
      std::exit(1);
    }
    o.actuating = canlog::is_actuating_bus(spec);
    outputs.push_back(std::move(o));
    return static_cast<int>(outputs.size() - 1);
  };
  const int default_out = opt.bus_spec.empty() ? -1 : output_for_spec(opt.bus_spec);
  std::vector<std::pair<std::string, int>> iface_map;
  for (const auto& [in, out] : opt.maps) iface_map.emplace_back(in, output_for_spec(out));
  auto route = [&](std::string_view iface) -> int {
    for (const auto& [in, idx] : iface_map) {
      if (in == iface) return idx;
    }
    return default_out;
  };

  // Wake-ups as close to the deadline as the kernel can: no timer slack (default 50 us).
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::uint64_t sent = 0;
  std::uint64_t dropped = 0;
  std::uint64_t send_errors = 0;
  std::uint64_t filtered = 0;
  std::uint64_t unrouted = 0;
  std::uint64_t withheld = 0;
  std::map<std::uint32_t, std::uint64_t> withheld_by_id;
  std::vector<std::int64_t> late_ns;  // actual send time - deadline
  late_ns.reserve(1U << 16U);

  const std::int64_t gap_cap_ns =
      opt.skip_gaps_s >= 0.0 ? static_cast<std::int64_t>(opt.skip_gaps_s * 1e9) : INT64_MAX;
  const std::int64_t t_start = mono_ns() + kStartLeadNs;
  std::int64_t loop_offset_ns = 0;   // wall (scaled) time at which the current pass starts
  std::int64_t last_deadline = t_start;
  bool ok = true;

  for (std::uint64_t pass = 0; (opt.loops == 0 || pass < opt.loops) && !g_stop.load(); ++pass) {
    if (pass > 0) reader.rewind();
    canlog::LogRecord rec;
    bool first = true;
    std::int64_t prev_log_ns = 0;
    std::int64_t log_elapsed_ns = 0;  // log time since the pass's first frame, gaps shortened
    loop_offset_ns = last_deadline - t_start;
    while (!g_stop.load() && reader.next(rec)) {
      if (first) {
        first = false;
      } else {
        std::int64_t gap = rec.time_ns - prev_log_ns;
        if (gap < 0) gap = 0;  // time going backwards in the log: send at once, keep the order
        if (gap > gap_cap_ns) gap = gap_cap_ns;
        log_elapsed_ns += gap;
      }
      prev_log_ns = rec.time_ns;

      const CanFrame& f = rec.frame;
      if (!opt.filters.empty() &&
          std::none_of(opt.filters.begin(), opt.filters.end(), [&](const IdFilter& x) { return x.matches(f); })) {
        ++filtered;
        continue;
      }
      if (std::any_of(opt.excludes.begin(), opt.excludes.end(), [&](const IdFilter& x) { return x.matches(f); })) {
        ++filtered;
        continue;
      }
      const int out = route(rec.iface);
      if (out < 0) {
        ++unrouted;
        continue;
      }
      Output& o = outputs[static_cast<std::size_t>(out)];
      if (o.actuating && !opt.allow_actuation && is_actuation_frame(f)) {
        if (withheld < kWithheldShown && !opt.quiet) {
          char line[canlog::kMaxLineChars + 1];
          const std::size_t n = canlog::format_candump_line(line, rec.time_ns, rec.iface, f);
          line[n - 1] = '\0';
          std::fprintf(stderr, "wmr-replay: withheld (line %zu, %s to %s): %s\n", rec.line, actuation_name(f.id),
                       o.spec.c_str(), line);
        }
        ++withheld;
        ++withheld_by_id[f.id];
        continue;
      }

      std::int64_t deadline = t_start;
      if (!opt.ignore_timestamps) {
        deadline = t_start + loop_offset_ns + static_cast<std::int64_t>(static_cast<double>(log_elapsed_ns) / opt.speed);
        sleep_until(deadline);
        if (g_stop.load()) break;
      }
      CanFrame out_frame = f;
      out_frame.timestamp_ns = 0;
      int tries = 0;
      for (;;) {
        const wmr::hal::SendResult r = o.bus->send(out_frame);
        if (r == wmr::hal::SendResult::kOk) {
          ++sent;
          break;
        }
        if (r == wmr::hal::SendResult::kError) {
          ++send_errors;
          break;
        }
        if (++tries > kMaxSendRetries || g_stop.load()) {
          o.bus->note_dropped();
          ++dropped;
          break;
        }
        timespec ts{0, kRetrySleepNs};
        nanosleep(&ts, nullptr);
      }
      if (!opt.ignore_timestamps) {
        late_ns.push_back(mono_ns() - deadline);
        last_deadline = deadline;
      }
      if (opt.verbose) {
        char line[canlog::kMaxLineChars];
        const std::size_t n = canlog::format_candump_line(line, rec.time_ns, rec.iface, f);
        std::fwrite(line, 1, n, stdout);
      }
    }
    if (reader.failed()) {
      std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
      ok = false;
      break;
    }
    if (opt.ignore_timestamps) last_deadline = mono_ns();
  }

  if (!opt.quiet) {
    std::fprintf(stderr, "wmr-replay: %llu frames sent, %llu dropped (bus full), %llu send errors, %llu filtered",
                 static_cast<unsigned long long>(sent), static_cast<unsigned long long>(dropped),
                 static_cast<unsigned long long>(send_errors), static_cast<unsigned long long>(filtered));
    if (unrouted != 0) std::fprintf(stderr, ", %llu on unmapped interfaces", static_cast<unsigned long long>(unrouted));
    if (reader.skipped_lines() != 0) {
      std::fprintf(stderr, ", %zu malformed lines skipped (first: line %zu, %s)", reader.skipped_lines(),
                   reader.first_skipped_line(), canlog::to_string(reader.first_skipped_error()));
    }
    std::fprintf(stderr, "\n");
    if (!late_ns.empty()) {
      std::sort(late_ns.begin(), late_ns.end());
      const auto pct = [&](double q) {
        return static_cast<double>(late_ns[static_cast<std::size_t>(q * static_cast<double>(late_ns.size() - 1))]) / 1e3;
      };
      std::fprintf(stderr, "wmr-replay: send lateness vs deadline: median %.1f us, p99 %.1f us, max %.1f us\n",
                   pct(0.5), pct(0.99), pct(1.0));
    }
  }
  if (withheld != 0) {
    std::fprintf(stderr, "wmr-replay: WITHHELD %llu actuation frames from real-bus outputs:",
                 static_cast<unsigned long long>(withheld));
    for (const auto& [id, n] : withheld_by_id) {
      std::fprintf(stderr, " %s 0x%03X x%llu", actuation_name(id), id, static_cast<unsigned long long>(n));
    }
    std::fprintf(stderr, "; pass --allow-actuation to send them (motors will move)\n");
  }
  return ok && send_errors == 0 ? 0 : 1;
}
