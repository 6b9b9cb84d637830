// wmr-record: records every frame of a bus to a candump -L log and/or a pcap file.
//   wmr-record --bus SPEC [--candump FILE] [--pcap FILE] [--iface NAME] [--count N] [--duration S]
//              [--stats FILE] [--ring FRAMES] [--local-timestamps] [--no-rt] [--quiet]
// Numbers are parsed strictly (hal/util/strict_number.hpp); a bad one is exit 2 with one line naming
// the option and its range, before any file is touched. Every output is checked before any is
// truncated; every write is checked: a full disk stops the recording with exit 1 and the number of
// frames that really are in the file (which is cut back to its last complete line).
// A receive thread does nothing but bus.receive() into a large lock-free single-producer /
// single-consumer ring; the main thread formats and writes in big blocks. A full ring drops the frame
// and counts it (it never blocks the receiver). On SIGINT/SIGTERM, --count or --duration the receiver
// stops (after a signal or the idle timeout it first takes what the kernel already queued on its socket:
// those frames arrived before the stop), the ring is drained, the files are flushed and closed, and the counters are printed on stderr
// and written to the stats file (default: FILE.stats next to the first output). The candump log itself
// stays pure frame lines: log2long and python-can's reader reject anything else.
// Timestamps: the backend's receive timestamp (frame.timestamp_ns: kernel SO_TIMESTAMPNS, CLOCK_REALTIME,
// for UDP and SocketCAN) when it is non-zero, else CLOCK_REALTIME when the receive thread got the frame
// (candump's convention); --local-timestamps always uses the latter.
#include <dirent.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hal/util/exit_status.hpp"
#include "hal/util/same_file.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "tools/canlog/bus_open.hpp"
#include "tools/canlog/canlog.hpp"
#include "tools/canlog/realtime.hpp"
#include "tools/record/candump_filter.hpp"

namespace {

using wmr::hal::CanFrame;
namespace canlog = wmr::tools::canlog;

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kReceiveTimeoutNs = 20'000'000;  // how often the receiver looks at the stop flag
constexpr std::int64_t kIdleSleepNs = 200'000;          // writer back-off when the ring is empty
constexpr int kUdpRcvBufBytes = 64 << 20;               // UDP socket receive buffer asked for
constexpr int kRxThreadFifoPriority = 20;               // SCHED_FIFO for the receiver, when permitted
constexpr std::int64_t kStopGraceNs = 1'000'000'000;    // after a stop request: longest wait for the receiver
// Documented ranges of the numeric options (--help).
constexpr unsigned long long kMaxCount = 1'000'000'000'000ULL;  // frames
constexpr double kMinDurationS = 1e-3;
constexpr double kMaxDurationS = 1e7;  // ~115 days
constexpr unsigned long long kMinRingFrames = 1024;
constexpr unsigned long long kMaxRingFrames = 1ULL << 24;    // 16 Mi frames (~400 MiB)
constexpr unsigned long long kMaxIdleMs = 1'000'000'000ULL;  // -T
// can-utils reads interface names into IFNAMSIZ (16) buffers: longer log names break canplayer.
constexpr std::size_t kMaxIfaceNameChars = 15;

// The inodes of this process's open sockets (from /proc/self/fd), with their fds.
std::vector<std::pair<int, unsigned long>> own_sockets() {
  std::vector<std::pair<int, unsigned long>> out;
  if (DIR* d = opendir("/proc/self/fd")) {
    while (dirent* e = readdir(d)) {
      char path[320];
      char link[64];
      std::snprintf(path, sizeof path, "/proc/self/fd/%s", e->d_name);
      const ssize_t n = readlink(path, link, sizeof link - 1);
      if (n <= 0) continue;
      link[n] = '\0';
      unsigned long ino = 0;
      if (std::sscanf(link, "socket:[%lu]", &ino) == 1) out.emplace_back(std::atoi(e->d_name), ino);
    }
    closedir(d);
  }
  return out;
}

// Raises the receive buffer of this process's UDP sockets (the bus backend's) to `bytes`, past
// net.core.rmem_max with SO_RCVBUFFORCE when permitted (CAP_NET_ADMIN), else as far as SO_RCVBUF goes.
// hal's BusOptions has no receive-buffer size; a recorder must hold a whole burst in the kernel while
// its receive thread is not running (a 20,000-frame burst arrives in ~70 ms). Returns the largest
// resulting SO_RCVBUF (the kernel reports twice the request), 0 if there was no UDP socket.
int raise_udp_rcvbuf(int bytes) {
  int best = 0;
  for (const auto& [fd, ino] : own_sockets()) {
    (void)ino;
    int type = 0;
    socklen_t len = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) continue;
    int domain = 0;
    len = sizeof domain;
    if (getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &len) != 0 || domain != AF_INET) continue;
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) != 0) {
      (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
    }
    int now = 0;
    len = sizeof now;
    if (getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &now, &len) == 0 && now > best) best = now;
  }
  return best;
}

// Datagrams the kernel dropped on this process's own UDP sockets because their buffer was full: the
// "drops" column of /proc/net/udp for the socket inodes found in /proc/self/fd. -1 if unavailable.
long long own_udp_socket_drops() {
  std::vector<unsigned long> inodes;
  for (const auto& [fd, ino] : own_sockets()) {
    (void)fd;
    inodes.push_back(ino);
  }
  FILE* f = std::fopen("/proc/net/udp", "r");
  if (f == nullptr) return -1;
  char line[512];
  long long drops = 0;
  if (std::fgets(line, sizeof line, f) == nullptr) {  // header
    std::fclose(f);
    return -1;
  }
  while (std::fgets(line, sizeof line, f) != nullptr) {
    // sl local rem st tx:rx tr:tm retrnsmt uid timeout inode ref pointer drops
    char* fields[16];
    int nf = 0;
    for (char* tok = std::strtok(line, " \n"); tok != nullptr && nf < 16; tok = std::strtok(nullptr, " \n")) {
      fields[nf++] = tok;
    }
    constexpr int kInodeField = 9;
    constexpr int kDropsField = 12;
    if (nf <= kDropsField) continue;
    const unsigned long ino = std::strtoul(fields[kInodeField], nullptr, 10);
    if (std::find(inodes.begin(), inodes.end(), ino) != inodes.end()) drops += std::atoll(fields[kDropsField]);
  }
  std::fclose(f);
  return drops;
}

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};

extern "C" void on_signal(int sig) {
  g_signal.store(sig);
  g_stop.store(true);
}

std::int64_t now_ns(clockid_t clk) {
  timespec ts{};
  clock_gettime(clk, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

// Lock-free SPSC ring of frames (power-of-two capacity).
class FrameRing {
 public:
  explicit FrameRing(std::size_t capacity_pow2) : mask_(capacity_pow2 - 1), slots_(capacity_pow2) {}
  bool push(const CanFrame& f) {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) > mask_) return false;
    slots_[h & mask_] = f;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  // Pops up to max frames into out; returns how many.
  std::size_t pop(CanFrame* out, std::size_t max) {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    const std::size_t h = head_.load(std::memory_order_acquire);
    std::size_t n = h - t;
    if (n > max) n = max;
    for (std::size_t i = 0; i < n; ++i) out[i] = slots_[(t + i) & mask_];
    tail_.store(t + n, std::memory_order_release);
    return n;
  }
  std::size_t high_water() const { return high_water_; }
  void note_fill() {
    const std::size_t fill = head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_relaxed);
    if (fill > high_water_) high_water_ = fill;
  }

 private:
  const std::size_t mask_;
  std::vector<CanFrame> slots_;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::size_t high_water_ = 0;  // receiver-side only
};

using wmr::tools::record::CandumpFilterSet;

struct Options {
  std::string bus_spec;
  CandumpFilterSet filters;          // candump's semantics (candump_filter.hpp); none given: every frame
  std::int64_t idle_timeout_ns = 0;  // -T: stop after this long without a frame (0: never)
  std::string candump_path;
  std::string pcap_path;
  std::string stats_path;
  std::string iface;
  std::uint64_t count = 0;  // 0 = unlimited
  double duration_s = 0.0;  // 0 = unlimited
  std::size_t ring_frames = std::size_t{1} << 20;
  bool local_timestamps = false;
  bool realtime = true;  // receive thread under SCHED_FIFO when permitted (--no-rt: off)
  bool quiet = false;
  bool auto_name = false;  // -l
};

[[noreturn]] void usage(int rc) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: wmr-record --bus SPEC | SPEC[,FILTER]...  [--candump FILE | -l] [--pcap FILE] [--iface NAME]\n"
               "                  [--count N | -n N] [--duration S] [-T MS] [--filter FILTER]... [--stats FILE]\n"
               "                  [--ring FRAMES] [--local-timestamps] [--no-rt] [--quiet]\n"
               "  SPEC: %s\n"
               "  -l             candump -l: the log is candump-YYYY-MM-DD_HHMMSS.log (local time) here\n"
               "  --iface NAME   interface name on every log line (default: the SocketCAN interface; udp0 for\n"
               "                 the UDP bus, lo0 for loopback), 1..%zu characters (what can-utils reads)\n"
               "  FILTER         candump's ID:MASK (pass when can_id & MASK == ID & MASK), ID~MASK (the others),\n"
               "                 j (all filters must pass, else any), #ERRMASK (error classes recorded; default all),\n"
               "                 hex; can_id has the EFF 80000000 / RTR 40000000 flags; an 8-digit ID is 29-bit\n"
               "                 (EFF added to ID, not to MASK), as candump.\n"
               "  -T MS          stop after MS ms without a (passing) frame, MS in [1, %llu] (candump -T)\n"
               "  --count N, -n N  stop after N frames, N in [1, %llu] (default: no limit)\n"
               "  --duration S   stop after S seconds, S in [%g, %g] (default: no limit)\n"
               "  --ring FRAMES  receive ring size in frames, in [%llu, %llu], rounded up to a power of two\n"
               "  --no-rt        no SCHED_FIFO for the receive thread\n"
               "  FILE '-' writes the candump log to stdout. Stops on SIGINT/SIGTERM, --count or --duration.\n"
               "  Exit 0: recorded; 1: bus or write error (the message gives the frames really written); 2: usage.\n",
               canlog::bus_spec_help(), kMaxIfaceNameChars, kMaxIdleMs, kMaxCount, kMinDurationS, kMaxDurationS,
               kMinRingFrames, kMaxRingFrames);
  std::exit(rc);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-record: %s needs a value (see --help)\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto num_u = [&](unsigned long long lo, unsigned long long hi) -> unsigned long long {
      const std::string v = val();
      unsigned long long x = 0;
      if (!wmr::util::take_uint("wmr-record", a.c_str(), v.c_str(), lo, hi, x)) std::exit(2);
      return x;
    };
    if (a == "--bus") o.bus_spec = val();
    else if (a == "--candump") o.candump_path = val();
    else if (a == "--pcap") o.pcap_path = val();
    else if (a == "--iface") {
      o.iface = val();
      if (o.iface.empty()) {
        std::fprintf(stderr, "wmr-record: --iface: an empty interface name\n");
        std::exit(2);
      }
    } else if (a == "--stats") o.stats_path = val();
    else if (a == "--count" || a == "-n") o.count = num_u(1, kMaxCount);
    else if (a == "-T" || a == "--idle-timeout-ms") {
      o.idle_timeout_ns = static_cast<std::int64_t>(num_u(1, kMaxIdleMs)) * 1'000'000;
    } else if (a == "--filter") {
      const std::string v = val();
      if (!wmr::tools::record::add_candump_filter(v, o.filters)) {
        std::fprintf(stderr,
                     "wmr-record: --filter: '%s' is not ID:MASK, ID~MASK, j or #ERRMASK (hex, at most 8 "
                     "digits each)\n",
                     v.c_str());
        std::exit(2);
      }
    } else if (a == "-l") o.auto_name = true;
    else if (a == "--duration") {
      const std::string v = val();
      if (!wmr::util::take_double("wmr-record", "--duration", v.c_str(), kMinDurationS, kMaxDurationS, o.duration_s)) {
        std::exit(2);
      }
    } else if (a == "--ring") o.ring_frames = static_cast<std::size_t>(num_u(kMinRingFrames, kMaxRingFrames));
    else if (a == "--local-timestamps") o.local_timestamps = true;
    else if (a == "--no-rt") o.realtime = false;
    else if (a == "--quiet") o.quiet = true;
    else if (a == "-h" || a == "--help") usage(0);
    else if (!a.empty() && a[0] != '-' && o.bus_spec.empty()) {
      // candump's positional <ifname>[,filter]*: the bus, then comma-separated filters.
      std::size_t start = a.find(',');
      o.bus_spec = a.substr(0, start);
      while (start != std::string::npos) {
        const std::size_t next = a.find(',', start + 1);
        const std::string ft = a.substr(start + 1, next == std::string::npos ? std::string::npos : next - start - 1);
        if (!wmr::tools::record::add_candump_filter(ft, o.filters)) {
          std::fprintf(stderr, "wmr-record: filter '%s' in '%s' is not ID:MASK, ID~MASK, j or #ERRMASK (hex)\n",
                       ft.c_str(), a.c_str());
          std::exit(2);
        }
        start = next;
      }
    } else {
      std::fprintf(stderr, "wmr-record: unknown argument '%s'\n", a.c_str());
      usage(2);
    }
  }
  if (o.auto_name) {
    if (!o.candump_path.empty()) {
      std::fprintf(stderr, "wmr-record: -l names the log itself: drop --candump\n");
      std::exit(2);
    }
    // candump -l: candump-YYYY-MM-DD_HHMMSS.log in the current directory, local time.
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    localtime_r(&now, &tm);
    char name[64];
    std::strftime(name, sizeof name, "candump-%Y-%m-%d_%H%M%S.log", &tm);
    o.candump_path = name;
  }
  if (!o.iface.empty()) {
    const bool bad = o.iface.size() > kMaxIfaceNameChars || std::any_of(o.iface.begin(), o.iface.end(), [](char c) {
                       return static_cast<unsigned char>(c) <= 0x20 || c == '(' || c == '#' || c == '=' ||
                              static_cast<unsigned char>(c) >= 0x7F;
                     });
    if (bad) {
      std::fprintf(stderr,
                   "wmr-record: --iface: '%s' is not an interface name (1..%zu printable characters, no "
                   "blanks, '(', '#' or '=')\n",
                   o.iface.c_str(), kMaxIfaceNameChars);
      std::exit(2);
    }
  }
  if (o.bus_spec.empty() || (o.candump_path.empty() && o.pcap_path.empty())) usage(2);
  std::size_t cap = kMinRingFrames;
  while (cap < o.ring_frames) cap <<= 1U;  // <= kMaxRingFrames, itself a power of two
  o.ring_frames = cap;
  if (o.iface.empty()) o.iface = canlog::default_iface_name(o.bus_spec);
  if (o.stats_path.empty()) {
    const std::string& base = (!o.candump_path.empty() && o.candump_path != "-") ? o.candump_path : o.pcap_path;
    if (!base.empty() && base != "-") o.stats_path = base + ".stats";
  }
  return o;
}

// Writes text to path through a temporary file in the same directory and rename(2): readers never see a
// half-written file, and a failure leaves the old file untouched.
bool write_file_atomic(const std::string& path, const char* text, std::size_t len) {
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(text, 1, len, f) == len && std::fflush(f) == 0;
  if (std::fclose(f) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-record");
  const Options opt = parse_args(argc, argv);
  const bool want_candump = !opt.candump_path.empty();
  const bool want_pcap = !opt.pcap_path.empty();
  // Two outputs on one file (a path, a symbolic or hard link to it): refused before anything is opened.
  {
    const wmr::util::OutputPath outs[] = {{"--candump", opt.candump_path.c_str()},
                                          {"--pcap", opt.pcap_path.c_str()},
                                          {"--stats", opt.stats_path.c_str()}};
    char msg[1024];
    if (!wmr::util::distinct_outputs(outs, sizeof outs / sizeof outs[0], msg, sizeof msg)) {
      std::fprintf(stderr, "wmr-record: %s\n", msg);
      return wmr::util::kExitUsage;
    }
  }
  // Every output is checked before any is created or truncated: a bad second path must not have
  // emptied the first one.
  for (const std::string* path : {&opt.candump_path, &opt.pcap_path, &opt.stats_path}) {
    if (path->empty()) continue;
    const std::string why = canlog::FileSink::check_writable(*path);
    if (!why.empty()) {
      std::fprintf(stderr, "wmr-record: %s\n", why.c_str());
      return 1;
    }
  }

  std::string err;
  canlog::OpenOptions open_opt;
  open_opt.want_error_frames = true;  // a recording keeps error frames (candump -e convention)
  std::unique_ptr<canlog::HostBus> bus = canlog::open_bus(opt.bus_spec, err, open_opt);
  if (!bus) {
    std::fprintf(stderr, "wmr-record: cannot open bus '%s': %s\n", opt.bus_spec.c_str(), err.c_str());
    return 1;
  }
  const int udp_rcvbuf = opt.bus_spec.rfind("udp", 0) == 0 ? raise_udp_rcvbuf(kUdpRcvBufBytes) : 0;
  canlog::CandumpWriter candump;
  canlog::PcapWriter pcap;
  if (want_candump && !candump.open(opt.candump_path)) {
    std::fprintf(stderr, "wmr-record: %s\n", candump.error().c_str());
    return 1;
  }
  if (want_pcap && !pcap.open(opt.pcap_path)) {
    std::fprintf(stderr, "wmr-record: %s\n", pcap.error().c_str());
    return 1;
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking receive returns early
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  // Shared with the receive thread; heap-allocated and never freed when the receiver has to be
  // abandoned (starved, see below), so it can never touch freed memory.
  struct Shared {
    explicit Shared(std::size_t ring_frames) : ring(ring_frames) {}
    FrameRing ring;
    std::atomic<std::uint64_t> received{0};
    std::atomic<std::uint64_t> ring_dropped{0};
    std::atomic<bool> rx_done{false};
    std::atomic<bool> bus_error{false};
    std::atomic<bool> rx_realtime{false};
    std::atomic<bool> idle_timeout{false};
    std::atomic<std::uint64_t> filtered{0};
  };
  auto* sh = new Shared(opt.ring_frames);
  const std::int64_t t_start_mono = now_ns(CLOCK_MONOTONIC);
  const std::int64_t t_end_mono =
      opt.duration_s > 0.0 ? t_start_mono + static_cast<std::int64_t>(opt.duration_s * 1e9) : INT64_MAX;
  wmr::hal::CanBus* const bus_ptr = bus.get();
  if (!opt.quiet) {
    // Tests wait for this line: from here on every frame on the bus is captured and signals stop cleanly.
    // After the ring is allocated (under load that took 0.7 s, and a stop then found no receiver yet).
    std::fprintf(stderr, "wmr-record: recording from %s%s%s\n", opt.bus_spec.c_str(), opt.auto_name ? " to " : "",
                 opt.auto_name ? opt.candump_path.c_str() : "");
  }

  std::thread rx([sh, bus_ptr, t_end_mono, &opt] {
    // Signals go to the main thread only.
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    // SCHED_FIFO under RLIMIT_RTTIME (a receiver that never blocks is dropped to SCHED_OTHER by the kernel).
    if (opt.realtime) sh->rx_realtime.store(wmr::tools::rt::enter_sched_fifo(kRxThreadFifoPriority));
    const bool local_ts = opt.local_timestamps;
    const std::uint64_t count = opt.count;
    CanFrame f{};
    std::uint64_t n = 0;
    std::uint64_t dropped = 0;
    std::uint64_t filtered = 0;
    std::int64_t last_rx_mono = now_ns(CLOCK_MONOTONIC);
    // One receive result: filtered, queued (or dropped on a full ring) and counted. False: stop receiving
    // (--count reached, or the bus is down).
    auto take = [&](wmr::hal::ReceiveResult r) {
      if (r == wmr::hal::ReceiveResult::kOk) {
        const std::uint32_t cid = canlog::socketcan_id(f);
        if (!opt.filters.passes(cid)) {
          sh->filtered.store(++filtered, std::memory_order_relaxed);
          return true;  // like a kernel filter: not received (candump -T counts only what passes)
        }
      }
      if (r == wmr::hal::ReceiveResult::kOk) {
        last_rx_mono = now_ns(CLOCK_MONOTONIC);
        if (local_ts || f.timestamp_ns == 0) f.timestamp_ns = now_ns(CLOCK_REALTIME);
        if (sh->ring.push(f)) {
          sh->ring.note_fill();
        } else {
          ++dropped;
          sh->ring_dropped.store(dropped, std::memory_order_relaxed);
        }
        ++n;
        sh->received.store(n, std::memory_order_relaxed);
        if (count != 0 && n >= count) return false;
      } else if (r == wmr::hal::ReceiveResult::kError) {
        sh->bus_error.store(true);
        return false;
      }
      return true;
    };
    bool more = true;
    while (more && !g_stop.load(std::memory_order_relaxed)) {
      const std::int64_t now_mono = now_ns(CLOCK_MONOTONIC);
      if (now_mono >= t_end_mono) break;
      if (opt.idle_timeout_ns > 0 && now_mono - last_rx_mono >= opt.idle_timeout_ns) {
        sh->idle_timeout.store(true);
        break;
      }
      std::int64_t timeout = kReceiveTimeoutNs;
      if (t_end_mono - now_mono < timeout) timeout = t_end_mono - now_mono;
      if (opt.idle_timeout_ns > 0 && last_rx_mono + opt.idle_timeout_ns - now_mono < timeout) {
        timeout = last_rx_mono + opt.idle_timeout_ns - now_mono;
      }
      more = take(bus_ptr->receive(f, timeout));
    }
    // A stop signal or the idle timeout: frames the kernel had already queued on our socket arrived before
    // the stop, so they are recorded too (a receiver that started late or was starved by a loaded machine
    // lost them; seen: a whole 0.15 s lockstep run). Polls only (timeout 0), at most one ring's worth.
    if (more && (g_stop.load(std::memory_order_relaxed) || sh->idle_timeout.load())) {
      for (std::size_t i = 0; i < opt.ring_frames; ++i) {
        const wmr::hal::ReceiveResult r = bus_ptr->receive(f, 0);
        if (r == wmr::hal::ReceiveResult::kTimeout || !take(r)) break;
      }
    }
    sh->rx_done.store(true, std::memory_order_release);
  });

  constexpr std::size_t kBatch = 4096;
  std::vector<CanFrame> batch(kBatch);
  std::uint64_t popped = 0;
  bool write_failed = false;
  bool rx_abandoned = false;
  std::int64_t stop_seen_ns = 0;
  std::int64_t last_flush = 0;
  for (;;) {
    const bool done = sh->rx_done.load(std::memory_order_acquire);
    const std::size_t n = sh->ring.pop(batch.data(), kBatch);
    for (std::size_t i = 0; i < n && !write_failed; ++i) {
      if (want_candump) candump.write(batch[i].timestamp_ns, opt.iface, batch[i]);
      if (want_pcap) pcap.write(batch[i].timestamp_ns, batch[i]);
    }
    popped += n;
    if (!write_failed && (candump.failed() || pcap.failed())) {
      write_failed = true;  // disk full / I/O error: stop, report what really is in the file
      g_stop.store(true);
    }
    if (n == 0) {
      if (done) break;  // rx_done was seen before this empty pop: nothing more can arrive
      const std::int64_t t = now_ns(CLOCK_MONOTONIC);
      if (g_stop.load()) {
        // A receive thread that does not come back within the grace time (starved by other real-time
        // work) is abandoned: what it queued is written, and the process exits without joining it.
        if (stop_seen_ns == 0) stop_seen_ns = t;
        if (t - stop_seen_ns > kStopGraceNs) {
          rx_abandoned = true;
          break;
        }
      }
      // Writing out while idle keeps the file current for `tail -f`.
      if (t - last_flush > kNsPerS / 4) {
        if (want_candump) candump.flush();
        if (want_pcap) pcap.flush();
        last_flush = t;
      }
      timespec ts{0, kIdleSleepNs};
      nanosleep(&ts, nullptr);
    }
  }
  if (!rx_abandoned) {
    rx.join();
  } else {
    rx.detach();
  }

  bool ok = true;
  if (want_candump && !candump.close()) {
    std::fprintf(stderr, "wmr-record: %s\n", candump.error().c_str());
    ok = false;
  }
  if (want_pcap && !pcap.close()) {
    std::fprintf(stderr, "wmr-record: %s\n", pcap.error().c_str());
    ok = false;
  }
  // Frames that really are in the file(s): complete lines / records only.
  std::uint64_t written = popped;
  if (want_candump) written = std::min<std::uint64_t>(written, candump.frames_written());
  if (want_pcap) written = std::min<std::uint64_t>(written, pcap.frames_written());

  const wmr::hal::BusCounters& c = bus->counters();
  const double elapsed_s = static_cast<double>(now_ns(CLOCK_MONOTONIC) - t_start_mono) / 1e9;
  // Kernel-side losses on our own sockets (UDP; SocketCAN reports its own through the bus counters).
  const long long kernel_drops = own_udp_socket_drops();
  const bool bus_error = sh->bus_error.load();
  const char* stop = write_failed ? "write-error"
                     : bus_error  ? "bus-error"
                                  : (g_signal.load() != 0      ? (rx_abandoned ? "signal-receiver-abandoned" : "signal")
                                     : sh->idle_timeout.load() ? "idle-timeout"
                                                               : "limit");
  char stats[1024];
  const int len = std::snprintf(
      stats, sizeof stats,
      "frames_received=%llu\nframes_written=%llu\ndropped=%llu\nkernel_socket_drops=%lld\n"
      "ring_capacity=%zu\nring_high_water=%zu\nbus_rx_ok=%llu\nbus_rx_rejected=%llu\nbus_error_frames=%llu\n"
      "rx_thread_sched_fifo=%d\nrx_thread_rt_demoted=%d\nudp_rcvbuf_bytes=%d\nelapsed_s=%.3f\nfiltered=%llu\n"
      "iface=%s\nstop=%s\n",
      static_cast<unsigned long long>(sh->received.load()), static_cast<unsigned long long>(written),
      static_cast<unsigned long long>(sh->ring_dropped.load()), kernel_drops, opt.ring_frames,
      rx_abandoned ? std::size_t{0} : sh->ring.high_water(), static_cast<unsigned long long>(c.rx_ok),
      static_cast<unsigned long long>(c.rx_rejected), static_cast<unsigned long long>(c.error_frames),
      sh->rx_realtime.load() ? 1 : 0, wmr::tools::rt::demoted() ? 1 : 0, udp_rcvbuf, elapsed_s,
      static_cast<unsigned long long>(sh->filtered.load()), opt.iface.c_str(), stop);
  if (!opt.stats_path.empty() && !write_file_atomic(opt.stats_path, stats, static_cast<std::size_t>(len))) {
    std::fprintf(stderr, "wmr-record: cannot write %s\n", opt.stats_path.c_str());
    ok = false;
  }
  if (!opt.quiet || write_failed || !ok) {
    std::fprintf(stderr,
                 "wmr-record: %llu frames written, %llu dropped (ring), %lld dropped by the kernel (socket "
                 "buffer full), %llu rejected by the bus, %.3f s%s%s%s\n",
                 static_cast<unsigned long long>(written), static_cast<unsigned long long>(sh->ring_dropped.load()),
                 kernel_drops, static_cast<unsigned long long>(c.rx_rejected), elapsed_s,
                 bus_error ? ", stopped by a bus error" : "",
                 write_failed ? ", STOPPED: write failed (the file holds only the frames counted here)" : "",
                 rx_abandoned ? ", receive thread did not stop in time (starved) and was abandoned" : "");
  }
  const int rc = (bus_error || write_failed || !ok) ? 1 : 0;
  if (rx_abandoned) {
    // The receiver may still be inside bus->receive(): leave without running destructors.
    std::fflush(stdout);
    std::fflush(stderr);
    _exit(rc);
  }
  delete sh;
  return rc;
}
