// wmr_cross_libm_probe: the C library's math functions that the firmware and the emulator call (sin, cos,
// sincos, tanh, atan2, log, sqrt, remainder) plus exp and pow, on a fixed pseudo-random set of arguments
// over the ranges they see, written as hex floats. Host and target outputs are compared bit for bit
// (tests/cross CMakeLists.txt): glibc's x86_64 build picks FMA variants of sin/cos/exp/log/pow at run
// time on FMA-capable CPUs, its aarch64 build is compiled with contraction, so agreement is a fact to
// check, not to assume.
//   wmr_cross_libm_probe [--n N] --out FILE
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

std::uint64_t g_state = 0x9E3779B97F4A7C15ULL;

// xorshift64*: uniform double in [0, 1)
double uniform() {
  g_state ^= g_state >> 12;
  g_state ^= g_state << 25;
  g_state ^= g_state >> 27;
  return static_cast<double>((g_state * 0x2545F4914F6CDD1DULL) >> 11) * 0x1.0p-53;
}

}  // namespace

int main(int argc, char** argv) {
  long n = 20000;
  const char* out_path = nullptr;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--n") == 0) {
      n = std::strtol(argv[i + 1], nullptr, 10);
    } else if (std::strcmp(argv[i], "--out") == 0) {
      out_path = argv[i + 1];
    }
  }
  if (out_path == nullptr || n <= 0) {
    std::fprintf(stderr, "usage: wmr_cross_libm_probe [--n N] --out FILE\n");
    return 2;
  }
  std::FILE* f = std::fopen(out_path, "w");
  if (f == nullptr) {
    std::perror(out_path);
    return 1;
  }
  std::fprintf(f, "x,sin,cos,sincos_s,sincos_c,tanh,atan2,log,sqrt,remainder,exp,pow\n");
  for (long i = 0; i < n; ++i) {
    // headings and phases (|x| up to 1e3 rad), with a tenth of the samples near zero and near k pi/2
    double x = (uniform() - 0.5) * 2000.0;
    if (i % 10 == 0) x = (uniform() - 0.5) * 1e-6;
    if (i % 10 == 1) x = std::floor((uniform() - 0.5) * 200.0) * 1.5707963267948966 + (uniform() - 0.5) * 1e-9;
    const double y = (uniform() - 0.5) * 100.0;
    double s = 0.0;
    double c = 0.0;
    ::sincos(x, &s, &c);
    std::fprintf(f, "%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a,%a\n", x, std::sin(x), std::cos(x), s, c, std::tanh(x / 50.0),
                 std::atan2(y, x), std::log(std::fabs(x) + 1e-300), std::sqrt(std::fabs(x)),
                 std::remainder(x, 6.283185307179586), std::exp(x / 20.0), std::pow(std::fabs(y) + 0.5, x / 300.0));
  }
  std::fclose(f);
  return 0;
}
