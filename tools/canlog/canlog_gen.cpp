// wmr-canlog-gen: writes a deterministic synthetic candump -L log (and optionally the same frames
// as pcap) for tests and benchmarks.
//   wmr-canlog-gen -o FILE [--pcap FILE] [--count N] [--seed S] [--kinds all|data|seq]
//                  [--period-us P] [--jitter-us J] [--start-s S] [--iface NAME] [--ns]
// kinds: all  = standard/extended data frames, remote frames (with and without DLC), error frames;
//        data = standard/extended data frames only;
//        seq  = id 0x123, DLC 8, bytes 0..3 = frame index (little-endian), for loss/order checks.
// --ns writes 9 fraction digits (the parser must accept both); --comment starts with a "#" line.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>

#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "tools/canlog/canlog.hpp"

namespace {

using wmr::hal::CanFrame;
namespace canlog = wmr::tools::canlog;

constexpr unsigned long long kMaxCount = 100'000'000ULL;
constexpr long long kMaxPeriodUs = 1'000'000;
constexpr long long kMaxStartS = 4'000'000'000LL;

[[noreturn]] void usage(int rc = 2) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: wmr-canlog-gen -o FILE [--pcap FILE] [--count N] [--seed S] [--kinds all|data|seq]\n"
               "                      [--period-us P] [--jitter-us J] [--start-s S] [--iface NAME] [--ns] [--comment]\n"
               "  --count N in [0, %llu]; --seed S in [0, 2^64-1]; --period-us / --jitter-us in [0, %lld];\n"
               "  --start-s S in [0, %lld]. Exit 2: usage error.\n",
               kMaxCount, kMaxPeriodUs, kMaxStartS);
  std::exit(rc);
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-canlog-gen");
  std::string out_path;
  std::string pcap_path;
  std::string kinds = "all";
  std::string iface = "can0";
  std::uint64_t count = 1000;
  std::uint64_t seed = 1;
  std::int64_t period_us = 1000;
  std::int64_t jitter_us = 0;
  std::int64_t start_s = 1700000000;
  bool ns = false;
  bool comment = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-canlog-gen: %s needs a value (see --help)\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    constexpr const char* kProg = "wmr-canlog-gen";
    bool ok = true;
    if (a == "-o") out_path = val();
    else if (a == "--pcap") pcap_path = val();
    else if (a == "--count") ok = wmr::util::take_uint(kProg, "--count", val().c_str(), 0, kMaxCount, count);
    else if (a == "--seed") ok = wmr::util::take_uint(kProg, "--seed", val().c_str(), 0, UINT64_MAX, seed);
    else if (a == "--kinds") kinds = val();
    else if (a == "--period-us")
      ok = wmr::util::take_int(kProg, "--period-us", val().c_str(), 0, kMaxPeriodUs, period_us);
    else if (a == "--jitter-us")
      ok = wmr::util::take_int(kProg, "--jitter-us", val().c_str(), 0, kMaxPeriodUs, jitter_us);
    else if (a == "--start-s") ok = wmr::util::take_int(kProg, "--start-s", val().c_str(), 0, kMaxStartS, start_s);
    else if (a == "--iface") iface = val();
    else if (a == "--ns") ns = true;
    else if (a == "--comment") comment = true;
    else if (a == "-h" || a == "--help") usage(0);
    else {
      std::fprintf(stderr, "wmr-canlog-gen: unknown argument %s (see --help)\n", a.c_str());
      std::exit(2);
    }
    if (!ok) std::exit(2);
  }
  if (out_path.empty() || (kinds != "all" && kinds != "data" && kinds != "seq")) usage();

  for (const std::string* path : {&out_path, &pcap_path}) {
    const std::string why = path->empty() ? std::string() : canlog::FileSink::check_writable(*path);
    if (!why.empty()) {
      std::fprintf(stderr, "wmr-canlog-gen: %s\n", why.c_str());
      return 1;
    }
  }
  canlog::FileSink sink;
  if (!sink.open(out_path)) {
    std::fprintf(stderr, "wmr-canlog-gen: %s\n", sink.error().c_str());
    return 1;
  }
  canlog::PcapWriter pcap;
  if (!pcap_path.empty() && !pcap.open(pcap_path)) {
    std::fprintf(stderr, "wmr-canlog-gen: %s\n", pcap.error().c_str());
    return 1;
  }
  // A comment line only on request: log2long (can-utils 2020.11) and python-can's reader reject lines
  // that are not frames, only canplayer/log2asc skip them.
  if (comment) sink.append("# wmr-canlog-gen synthetic log\n", 31);

  std::mt19937_64 rng(seed);
  constexpr std::int64_t kNsPerUs = 1000;
  constexpr std::int64_t kNsPerS = 1'000'000'000;
  std::int64_t t_ns = start_s * kNsPerS;
  for (std::uint64_t k = 0; k < count; ++k) {
    CanFrame f{};
    const std::uint64_t r = rng();
    if (kinds == "seq") {
      f.id = 0x123;
      f.dlc = 8;
      for (int b = 0; b < 4; ++b) f.data[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(k >> (8 * b));
      for (int b = 4; b < 8; ++b) f.data[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(r >> (8 * b));
    } else {
      const unsigned kind = kinds == "all" ? static_cast<unsigned>(r % 16U) : static_cast<unsigned>(r % 12U);
      f.extended = (r >> 8U) % 3U == 0U;
      f.id = static_cast<std::uint32_t>(r >> 16U) & (f.extended ? CanFrame::kExtIdMask : CanFrame::kStdIdMask);
      f.dlc = static_cast<std::uint8_t>((r >> 48U) % 9U);
      if (kind < 12U) {
        const std::uint64_t d = rng();
        for (std::uint8_t b = 0; b < f.dlc; ++b) f.data[b] = static_cast<std::uint8_t>(d >> (8U * b));
      } else if (kind < 15U) {
        f.rtr = true;  // remote frame, DLC 0..8
      } else {
        f.error = true;  // error class bits in the id, CAN_ERR_DLC data bytes
        f.extended = false;
        f.id = static_cast<std::uint32_t>(r >> 16U) & 0x1FFU;
        f.dlc = canlog::kErrDlc;
        const std::uint64_t d = rng();
        for (std::uint8_t b = 0; b < f.dlc; ++b) f.data[b] = static_cast<std::uint8_t>(d >> (8U * b));
      }
    }
    char* p = sink.reserve(canlog::kMaxLineChars + 3);
    std::size_t n = canlog::format_candump_line(p, t_ns, iface, f);
    if (ns) {
      // turn "(S.uuuuuu)" into "(S.uuuuuunnn)": the same instant with 9 digits
      char* close = static_cast<char*>(std::memchr(p, ')', n));
      std::memmove(close + 3, close, n - static_cast<std::size_t>(close - p));
      const auto sub_us = static_cast<unsigned>(t_ns % kNsPerUs);
      close[0] = static_cast<char>('0' + sub_us / 100U);
      close[1] = static_cast<char>('0' + (sub_us / 10U) % 10U);
      close[2] = static_cast<char>('0' + sub_us % 10U);
      n += 3;
    }
    sink.commit(n);
    if (!pcap_path.empty()) pcap.write(t_ns, f);
    std::int64_t dt_ns = period_us * kNsPerUs;
    if (jitter_us > 0) dt_ns += static_cast<std::int64_t>(rng() % static_cast<std::uint64_t>(jitter_us)) * kNsPerUs;
    if (ns) dt_ns += static_cast<std::int64_t>(rng() % static_cast<std::uint64_t>(kNsPerUs));
    t_ns += dt_ns;
  }
  const bool ok = sink.close() && (pcap_path.empty() || pcap.close());
  if (!ok) {
    std::fprintf(stderr, "wmr-canlog-gen: write failed: %s%s\n", sink.error().c_str(), pcap.error().c_str());
    return 1;
  }
  return 0;
}
