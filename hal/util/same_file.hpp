// Two outputs of one program must not be one file: `--pcap` naming the `--candump` file (or a symbolic or
// hard link to it) would have the second writer destroy the first one's output. Existing files are
// compared by device and inode (stat(2) follows links); a file still to be created by the real path of
// its folder and its name; "-" (stdout) is one file. No heap (fixed buffers), no exceptions: usable in the
// firmware's start-up.
#pragma once

#include <limits.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstring>

namespace wmr::util {

struct OutputPath {
  const char* option;  // e.g. "--pcap"
  const char* path;    // nullptr or "" : not given
};

namespace detail {

// The real path of `path`'s folder joined with its last component; false if the folder does not resolve.
[[nodiscard]] inline bool resolved_name(const char* path, char (&out)[PATH_MAX]) {
  const char* slash = std::strrchr(path, '/');
  char dir[PATH_MAX];
  const char* base = path;
  if (slash == nullptr) {
    std::snprintf(dir, sizeof dir, ".");
  } else {
    const std::size_t n = static_cast<std::size_t>(slash - path);
    if (n + 1 > sizeof dir) return false;
    std::memcpy(dir, path, n);
    dir[n] = '\0';
    if (n == 0) std::snprintf(dir, sizeof dir, "/");
    base = slash + 1;
  }
  char real[PATH_MAX];
  if (::realpath(dir, real) == nullptr) return false;
  return std::snprintf(out, sizeof out, "%s/%s", real, base) < static_cast<int>(sizeof out);
}

}  // namespace detail

// Whether a and b name the same file (see above).
[[nodiscard]] inline bool same_file(const char* a, const char* b) {
  const bool a_out = std::strcmp(a, "-") == 0, b_out = std::strcmp(b, "-") == 0;
  if (a_out || b_out) return a_out && b_out;
  struct stat sa {}, sb {};
  const bool a_exists = ::stat(a, &sa) == 0, b_exists = ::stat(b, &sb) == 0;
  if (a_exists && b_exists) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  if (a_exists != b_exists) return false;
  char ra[PATH_MAX], rb[PATH_MAX];
  if (!detail::resolved_name(a, ra) || !detail::resolved_name(b, rb)) return std::strcmp(a, b) == 0;
  return std::strcmp(ra, rb) == 0;
}

// The first two given outputs that are one file: false and a one-line message in msg
// ("--pcap x is the same file as --candump y"); true if all are distinct.
[[nodiscard]] inline bool distinct_outputs(const OutputPath* outs, std::size_t n, char* msg, std::size_t msg_size) {
  for (std::size_t i = 0; i < n; ++i) {
    if (outs[i].path == nullptr || outs[i].path[0] == '\0') continue;
    for (std::size_t j = 0; j < i; ++j) {
      if (outs[j].path == nullptr || outs[j].path[0] == '\0') continue;
      if (same_file(outs[i].path, outs[j].path)) {
        std::snprintf(msg, msg_size, "%s %s is the same file as %s %s: refusing to write both", outs[i].option,
                      outs[i].path, outs[j].option, outs[j].path);
        return false;
      }
    }
  }
  return true;
}

}  // namespace wmr::util
