// wmr-canlog: log file utilities.
//   wmr-canlog convert IN OUT [--iface NAME] [--lenient]
// Converts a candump -L log to a pcap (LINKTYPE_CAN_SOCKETCAN, nanosecond timestamps) or a pcap back to a
// candump -L log; the direction comes from IN's content (a pcap magic number or not). Streaming: one
// frame at a time, memory O(1) in the file size. A pcap holds no interface name: pcap -> candump writes
// --iface NAME on every line (default can0); candump -> pcap drops the names (a log with several
// interfaces is converted, and the count of interfaces is reported). Every write is checked (FileSink):
// a failed write is exit 1 with the number of frames really in OUT, never "ok".
// Exit 0 converted, 1 read or write error, 2 usage.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hal/util/exit_status.hpp"
#include "hal/util/same_file.hpp"
#include "hal/util/version.hpp"
#include "tools/canlog/canlog.hpp"

namespace {

namespace canlog = wmr::tools::canlog;
// can-utils reads interface names into IFNAMSIZ (16) buffers: a longer name in a log breaks canplayer.
constexpr std::size_t kMaxIfaceNameChars = 15;

[[noreturn]] void usage(int rc) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: wmr-canlog convert IN OUT [--iface NAME] [--lenient]\n"
               "  IN a candump -L log -> OUT a pcap (LINKTYPE_CAN_SOCKETCAN, ns timestamps), or IN a pcap -> OUT a\n"
               "  candump -L log (direction from IN's content). pcap has no interface names: pcap -> candump\n"
               "  writes --iface NAME (default can0, 1..%zu characters, no blanks). --lenient: malformed\n"
               "  candump lines are skipped and counted. OUT '-' is stdout. Streaming, memory O(1).\n"
               "  Exit 0 converted, 1 read/write error (the message gives the frames really written), 2 usage.\n",
               kMaxIfaceNameChars);
  std::exit(rc);
}

int convert(const std::string& in, const std::string& out, const std::string& iface, bool lenient) {
  if (wmr::util::same_file(in.c_str(), out.c_str())) {  // writing OUT would truncate IN before it is read
    std::fprintf(stderr, "wmr-canlog: OUT %s is the same file as IN %s: refusing to overwrite the input\n", out.c_str(),
                 in.c_str());
    return wmr::util::kExitUsage;
  }
  const std::string why = canlog::FileSink::check_writable(out);
  if (!why.empty()) {
    std::fprintf(stderr, "wmr-canlog: %s\n", why.c_str());
    return 1;
  }
  if (canlog::PcapReader::looks_like_pcap(in)) {
    canlog::PcapReader r;
    if (!r.open(in)) {
      std::fprintf(stderr, "wmr-canlog: %s\n", r.error().c_str());
      return 1;
    }
    canlog::CandumpWriter w;
    if (!w.open(out)) {
      std::fprintf(stderr, "wmr-canlog: %s\n", w.error().c_str());
      return 1;
    }
    wmr::hal::CanFrame f{};
    std::int64_t t = 0;
    while (!w.failed() && r.next(f, t)) w.write(t, iface, f);
    const bool closed = w.close();
    if (r.byte_swapped_ids() != 0) {
      std::fprintf(stderr,
                   "wmr-canlog: warning: %s: %llu CAN ids were in host (little-endian) byte order, not the "
                   "big-endian of LINKTYPE_CAN_SOCKETCAN; read swapped (tshark: can.byte_swap)\n",
                   in.c_str(), static_cast<unsigned long long>(r.byte_swapped_ids()));
    }
    if (r.failed()) std::fprintf(stderr, "wmr-canlog: %s\n", r.error().c_str());
    if (!closed || w.failed()) std::fprintf(stderr, "wmr-canlog: %s\n", w.error().c_str());
    const bool ok = !r.failed() && closed && !w.failed();
    std::fprintf(stderr, "wmr-canlog: %s%llu frames written to %s (candump -L, interface %s)\n",
                 ok ? "" : "FAILED: ", static_cast<unsigned long long>(w.frames_written()), out.c_str(), iface.c_str());
    return ok ? 0 : 1;
  }
  canlog::LogReader r;
  if (!r.open(in, lenient)) {
    std::fprintf(stderr, "wmr-canlog: %s\n", r.error_message().c_str());
    return 1;
  }
  canlog::PcapWriter w;
  if (!w.open(out)) {
    std::fprintf(stderr, "wmr-canlog: %s\n", w.error().c_str());
    return 1;
  }
  std::vector<std::string> ifaces;  // distinct interface names (a handful)
  canlog::LogRecord rec;
  while (!w.failed() && r.next(rec)) {
    if (ifaces.size() < 64 && std::find(ifaces.begin(), ifaces.end(), rec.iface) == ifaces.end()) {
      ifaces.emplace_back(rec.iface);
    }
    w.write(rec.time_ns, rec.frame);
  }
  const bool closed = w.close();
  if (r.failed()) std::fprintf(stderr, "wmr-canlog: %s\n", r.error_message().c_str());
  if (!closed || w.failed()) std::fprintf(stderr, "wmr-canlog: %s\n", w.error().c_str());
  const bool ok = !r.failed() && closed && !w.failed();
  std::fprintf(stderr, "wmr-canlog: %s%llu frames written to %s (pcap)",
               ok ? "" : "FAILED: ", static_cast<unsigned long long>(w.frames_written()), out.c_str());
  if (ifaces.size() > 1) std::fprintf(stderr, ", %zu interfaces merged (pcap has no interface names)", ifaces.size());
  if (r.skipped_lines() != 0) std::fprintf(stderr, ", %zu malformed lines skipped", r.skipped_lines());
  std::fprintf(stderr, "\n");
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-canlog");
  std::vector<std::string> pos;
  std::string iface = "can0";
  bool lenient = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") usage(0);
    if (a == "--iface") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-canlog: --iface needs a value (see --help)\n");
        return 2;
      }
      iface = argv[++i];
      const bool bad_char = std::any_of(iface.begin(), iface.end(), [](char c) {
        return c == ' ' || c == '\t' || c == '\n' || c == '(' || c == '#' || static_cast<unsigned char>(c) < 0x21;
      });
      if (iface.empty() || iface.size() > kMaxIfaceNameChars || bad_char) {
        std::fprintf(stderr, "wmr-canlog: --iface: '%s' is not an interface name (1..%zu characters, no blanks)\n",
                     iface.c_str(), kMaxIfaceNameChars);
        return 2;
      }
    } else if (a == "--lenient") {
      lenient = true;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      std::fprintf(stderr, "wmr-canlog: unknown option '%s'\n", a.c_str());
      usage(2);
    } else {
      pos.push_back(a);
    }
  }
  if (pos.empty()) usage(2);
  if (pos[0] == "convert") {
    if (pos.size() != 3) {
      std::fprintf(stderr, "wmr-canlog: convert needs IN and OUT\n");
      usage(2);
    }
    if (pos[1] == pos[2]) {
      std::fprintf(stderr, "wmr-canlog: IN and OUT are the same file\n");
      return 2;
    }
    return convert(pos[1], pos[2], iface, lenient);
  }
  std::fprintf(stderr, "wmr-canlog: unknown command '%s'\n", pos[0].c_str());
  usage(2);
}
