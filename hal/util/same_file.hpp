// Two outputs of one program must not be one file: `--pcap` naming the `--candump` file (or a symbolic or
// hard link to it) would have the second writer destroy the first one's output. Existing files are
// compared by device and inode (stat(2) follows links); a file still to be created by its name and its
// folder's device and inode; "-" (stdout) is one file. No heap, small stack buffers, no exceptions: usable
// in the firmware's start-up.
#pragma once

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

inline constexpr std::size_t kDirBytes = 256;  // a longer folder name: compared as text (no PATH_MAX buffers)

// The folder part of `path` ("." without a '/') into out; false if it does not fit.
[[nodiscard]] inline bool dir_of(const char* path, char (&out)[kDirBytes]) {
  const char* slash = std::strrchr(path, '/');
  if (slash == nullptr) return std::snprintf(out, sizeof out, ".") > 0;
  const std::size_t n = slash == path ? 1 : static_cast<std::size_t>(slash - path);
  if (n + 1 > sizeof out) return false;
  std::memcpy(out, path, n);
  out[n] = '\0';
  return true;
}

[[nodiscard]] inline const char* base_of(const char* path) {
  const char* slash = std::strrchr(path, '/');
  return slash == nullptr ? path : slash + 1;
}

}  // namespace detail

// Whether a and b name the same file: existing files by device and inode; two files still to be created by
// their name and their folder's device and inode; "-" (stdout) only equals "-".
[[nodiscard]] inline bool same_file(const char* a, const char* b) {
  const bool a_out = std::strcmp(a, "-") == 0, b_out = std::strcmp(b, "-") == 0;
  if (a_out || b_out) return a_out && b_out;
  struct stat sa {
  }, sb{};
  const bool a_exists = ::stat(a, &sa) == 0, b_exists = ::stat(b, &sb) == 0;
  if (a_exists && b_exists) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  if (a_exists != b_exists) return false;
  if (std::strcmp(detail::base_of(a), detail::base_of(b)) != 0) return false;
  char da[detail::kDirBytes], db[detail::kDirBytes];
  if (!detail::dir_of(a, da) || !detail::dir_of(b, db)) return std::strcmp(a, b) == 0;
  struct stat pa {
  }, pb{};
  if (::stat(da, &pa) != 0 || ::stat(db, &pb) != 0) return std::strcmp(a, b) == 0;
  return pa.st_dev == pb.st_dev && pa.st_ino == pb.st_ino;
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
