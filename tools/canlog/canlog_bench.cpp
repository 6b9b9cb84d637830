// wmr-canlog-bench: parse speed of a candump -L log, ours next to python-can's reader, same file,
// same run. A benchmark, not a test: it prints numbers and never fails on them.
//   wmr-canlog-bench [--frames N] [--file PATH] [--repeat R] [--python PY] [--no-python]
// Without --file a synthetic log of N frames (all frame kinds) is generated in /tmp first.
#include <sys/wait.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "tools/canlog/canlog.hpp"

namespace canlog = wmr::tools::canlog;
using wmr::hal::CanFrame;

namespace {

bool generate(const std::string& path, std::uint64_t frames) {
  canlog::CandumpWriter w;
  if (!w.open(path)) return false;
  std::mt19937_64 rng(42);
  std::int64_t t_ns = 1700000000LL * 1'000'000'000LL;
  for (std::uint64_t k = 0; k < frames; ++k) {
    const std::uint64_t r = rng();
    CanFrame f{};
    f.extended = (r & 3U) == 0U;
    f.id = static_cast<std::uint32_t>(r >> 8U) & (f.extended ? CanFrame::kExtIdMask : CanFrame::kStdIdMask);
    f.dlc = static_cast<std::uint8_t>((r >> 40U) % 9U);
    const std::uint64_t d = rng();
    for (std::uint8_t b = 0; b < f.dlc; ++b) f.data[b] = static_cast<std::uint8_t>(d >> (8U * b));
    if ((r >> 50U) % 32U == 0U) {
      f.rtr = true;
      f.data = {};
    }
    w.write(t_ns, "can0", f);
    t_ns += 1'000'000 + static_cast<std::int64_t>((r >> 20U) % 1000U) * 1000;
  }
  return w.close();
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-canlog-bench");
  std::uint64_t frames = 1'000'000;
  std::string path;
  std::string python = "/usr/bin/python3";
  int repeat = 3;
  bool with_python = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    constexpr const char* kProg = "wmr-canlog-bench";
    if (a == "--frames") {
      if (!wmr::util::take_uint(kProg, "--frames", val().c_str(), 1, 100'000'000ULL, frames)) return 2;
    } else if (a == "--file") path = val();
    else if (a == "--repeat") {
      if (!wmr::util::take_int(kProg, "--repeat", val().c_str(), 1, 100, repeat)) return 2;
    } else if (a == "--python") python = val();
    else if (a == "--no-python") with_python = false;
    else {
      std::fprintf(
          stderr,
          "usage: wmr-canlog-bench [--frames N in [1, 1e8]] [--file PATH] [--repeat R in [1, 100]] [--python PY] [--no-python]\n");
      return 2;
    }
  }
  if (path.empty()) {
    path = "/tmp/wmr-canlog-bench-" + std::to_string(frames) + ".log";
    if (!generate(path, frames)) {
      std::fprintf(stderr, "wmr-canlog-bench: cannot write %s\n", path.c_str());
      return 1;
    }
  }

  double best_fps = 0.0;
  std::uint64_t n = 0;
  std::uint64_t checksum = 0;
  std::size_t bytes = 0;
  for (int rep = 0; rep < repeat; ++rep) {
    canlog::LogReader r;
    const auto t0 = std::chrono::steady_clock::now();
    if (!r.open(path)) {
      std::fprintf(stderr, "wmr-canlog-bench: %s\n", r.error_message().c_str());
      return 1;
    }
    canlog::LogRecord rec;
    n = 0;
    while (r.next(rec)) {
      ++n;
      checksum += rec.frame.id + rec.frame.data[0] + static_cast<std::uint64_t>(rec.time_ns);
    }
    const auto t1 = std::chrono::steady_clock::now();
    if (r.failed()) {
      std::fprintf(stderr, "wmr-canlog-bench: %s\n", r.error_message().c_str());
      return 1;
    }
    bytes = r.size_bytes();
    const double s = std::chrono::duration<double>(t1 - t0).count();
    const double fps = static_cast<double>(n) / s;
    if (fps > best_fps) best_fps = fps;
  }
  std::printf("file: %s (%llu frames, %.1f MB)\n", path.c_str(), static_cast<unsigned long long>(n),
              static_cast<double>(bytes) / 1e6);
  std::printf("wmr canlog::LogReader   : %12.0f frames/s  (best of %d, checksum %llx)\n", best_fps, repeat,
              static_cast<unsigned long long>(checksum));

  if (with_python) {
    const std::string cmd = python +
                            " -c \"import sys,time,can\n"
                            "t0=time.perf_counter(); n=0\n"
                            "for m in can.CanutilsLogReader(sys.argv[1]): n+=1\n"
                            "t=time.perf_counter()-t0; print(n, n/t)\" " +
                            path;
    FILE* p = ::popen(cmd.c_str(), "r");
    unsigned long long pn = 0;
    double pfps = 0.0;
    const int got = p != nullptr ? std::fscanf(p, "%llu %lf", &pn, &pfps) : 0;
    const int rc = p != nullptr ? ::pclose(p) : -1;
    if (got == 2 && rc == 0) {
      std::printf("python-can %s: %12.0f frames/s  (%llu frames)\n", "CanutilsLogReader", pfps, pn);
      std::printf("ratio ours / python-can : %12.1f x\n", best_fps / pfps);
    } else {
      std::printf("python-can reader not available (rc %d)\n", rc);
    }
  }
  return 0;
}
