// The build's identity for --version, start-up lines and stats files: project version, `git describe` of
// the source tree at configure time, build type, target, compiler (cmake/WmrVersion.cmake generates
// hal/util/version_info.hpp). No heap; stdio only.
//
//   int main(int argc, char** argv) {
//     if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-sim");
#pragma once

#include <cstdio>
#include <cstring>

#include "hal/util/version_info.hpp"

namespace wmr::util {

// One line: "0.1.0 (git 1a2b3c4-dirty, Release, aarch64-Linux static, GNU 12.2.0)".
inline int format_version(char* out, std::size_t size) {
  return std::snprintf(out, size, "%s (git %s, %s, %s, %s)", build::kProjectVersion, build::kGitDescribe,
                       build::kBuildType, build::kTarget, build::kCompiler);
}

// True if any argument is exactly --version (it wins over every other option, as in GNU programs).
[[nodiscard]] inline bool version_requested(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--version") == 0) return true;
  }
  return false;
}

// Prints "PROGRAM VERSION-LINE" on stdout; returns the exit status for main (0; 1 if stdout failed).
inline int print_version(const char* program) {
  char line[256];
  format_version(line, sizeof line);
  const bool ok = std::printf("%s %s\n", program, line) > 0 && std::fflush(stdout) == 0;
  return ok ? 0 : 1;
}

}  // namespace wmr::util
