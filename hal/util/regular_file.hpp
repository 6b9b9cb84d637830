// Opening an input file that is read whole at start-up (a configuration, a waypoint file, a CAN log):
// only a regular file is accepted. A FIFO without a writer would block open(2) forever and one with a
// writer that never closes would block read(2); a device or a socket is not a file either. The open is
// non-blocking (O_NONBLOCK: open(2) of a FIFO returns at once), fstat(2) then names the type, and a
// regular file gets its blocking mode back. No heap, no exceptions: usable in the firmware's start-up.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

namespace wmr::util {

struct InputFile {
  int fd = -1;            // >= 0: an open regular file (the caller closes it)
  int error = 0;          // errno of the failed open(2)/fstat(2) (EISDIR: a directory); 0: not regular
  const char* type = "";  // what it is when it is not a regular file ("a FIFO", "a directory", ...)
  [[nodiscard]] bool ok() const { return fd >= 0; }
};

[[nodiscard]] inline const char* file_type_name(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Opens `path` read-only; refuses what is not a regular file (symbolic links are followed).
[[nodiscard]] inline InputFile open_regular_file(const char* path) {
  InputFile r;
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) {
    r.error = errno;
    return r;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    r.error = errno;
    ::close(fd);
    return r;
  }
  if (!S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode)) r.error = EISDIR;  // "Is a directory", as read(2) would say
    r.type = file_type_name(st.st_mode);
    ::close(fd);
    return r;
  }
  const int fl = ::fcntl(fd, F_GETFL);
  if (fl >= 0) (void)::fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
  r.fd = fd;
  return r;
}

}  // namespace wmr::util
