// canlog: candump -L text format and pcap (LINKTYPE_CAN_SOCKETCAN) writer. See canlog.hpp.
#include "tools/canlog/canlog.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace wmr::tools::canlog {
namespace {

constexpr char kHexUpper[] = "0123456789ABCDEF";
constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kNsPerUs = 1'000;
constexpr int kSecondsDigits = 10;  // candump: %010lu
// Fraction digits: python-can's reader takes the timestamp with float(), so any width is a valid log; ours
// keeps nanoseconds (the first 9 digits, shorter ones right-padded; digits below 1 ns are dropped) and
// bounds the width (a line is short: kMaxLineChars).
constexpr std::size_t kMaxFractionDigits = 18;
constexpr std::size_t kNsDigits = 9;
constexpr std::size_t kMaxSecondsDigits = 19;  // fits int64 nanoseconds only up to ~9.2e9 s; checked below

// 0..15 for a hex digit (either case), 0xFF otherwise: one table load per character.
struct HexTable {
  std::uint8_t v[256];
  constexpr HexTable() : v{} {
    for (int c = 0; c < 256; ++c) {
      v[c] = 0xFF;
      if (c >= '0' && c <= '9') v[c] = static_cast<std::uint8_t>(c - '0');
      if (c >= 'A' && c <= 'F') v[c] = static_cast<std::uint8_t>(c - 'A' + 10);
      if (c >= 'a' && c <= 'f') v[c] = static_cast<std::uint8_t>(c - 'a' + 10);
    }
  }
};
constexpr HexTable kHexTable{};
inline std::uint8_t hex_value(char c) { return kHexTable.v[static_cast<unsigned char>(c)]; }

constexpr bool is_space(char c) { return c == ' ' || c == '\t'; }

// Writes v in decimal, at least min_digits wide, zero padded. Returns chars written.
std::size_t put_decimal(char* p, std::uint64_t v, int min_digits) {
  char tmp[24];
  int n = 0;
  do {
    tmp[n++] = static_cast<char>('0' + v % 10U);
    v /= 10U;
  } while (v != 0U);
  while (n < min_digits) tmp[n++] = '0';
  for (int i = 0; i < n; ++i) p[i] = tmp[n - 1 - i];
  return static_cast<std::size_t>(n);
}

// Parses "ID" of exactly n hex digits.
bool parse_hex_fixed(const char* p, std::size_t n, std::uint32_t& out) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t h = hex_value(p[i]);
    if (h == 0xFF) return false;
    v = (v << 4U) | h;
  }
  out = v;
  return true;
}

}  // namespace

const char* to_string(ParseError e) {
  switch (e) {
    case ParseError::kOk:
      return "ok";
    case ParseError::kNotAFrame:
      return "not a frame line";
    case ParseError::kBadTimestamp:
      return "bad timestamp, expected (SECONDS.FRACTION) with 6 or 9 fraction digits";
    case ParseError::kMissingIface:
      return "missing interface name";
    case ParseError::kIfaceTooLong:
      return "interface name too long";
    case ParseError::kBadId:
      return "bad CAN id, expected 3 (standard) or 8 (extended) hex digits";
    case ParseError::kMissingHash:
      return "missing '#' after the CAN id";
    case ParseError::kCanFdUnsupported:
      return "unsupported (CAN FD): ID##... frames are not classic CAN";
    case ParseError::kBadData:
      return "bad data, expected hex byte pairs";
    case ParseError::kDataTooLong:
      return "more than 8 data bytes";
    case ParseError::kBadRtrDlc:
      return "bad remote frame length, expected R or R0..R8";
    case ParseError::kTrailingGarbage:
      return "unexpected characters after the frame";
    case ParseError::kLineTooLong:
      return "line too long for a candump -L frame";
    case ParseError::kNoFrames:
      return "no candump -L frame line in the file";
  }
  return "unknown error";
}

std::uint32_t socketcan_id(const hal::CanFrame& f) {
  if (f.error) return kErrFlag | (f.id & hal::CanFrame::kExtIdMask);
  std::uint32_t id = f.extended ? (kEffFlag | (f.id & hal::CanFrame::kExtIdMask)) : (f.id & hal::CanFrame::kStdIdMask);
  if (f.rtr) id |= kRtrFlag;
  return id;
}

ParseError parse_candump_line(std::string_view line, LogRecord& out) {
  const char* p = line.data();
  const char* end = p + line.size();
  while (end > p && (end[-1] == '\r' || end[-1] == '\n')) --end;
  while (p < end && is_space(*p)) ++p;  // leading blanks (hand-edited logs) do not hide a frame
  if (p == end || *p != '(') return ParseError::kNotAFrame;
  ++p;

  // (SECONDS.FRACTION)
  std::uint64_t sec = 0;
  std::size_t nsec_digits = 0;
  const char* s0 = p;
  while (p < end && *p >= '0' && *p <= '9') {
    sec = sec * 10U + static_cast<std::uint64_t>(*p - '0');
    ++p;
  }
  const std::size_t sec_digits = static_cast<std::size_t>(p - s0);
  if (sec_digits == 0 || sec_digits > kMaxSecondsDigits || p == end || *p != '.') return ParseError::kBadTimestamp;
  if (sec > static_cast<std::uint64_t>(INT64_MAX / kNsPerS) - 1U) return ParseError::kBadTimestamp;
  ++p;
  std::uint64_t frac = 0;
  const char* f0 = p;
  while (p < end && *p >= '0' && *p <= '9') {
    if (static_cast<std::size_t>(p - f0) < kNsDigits) frac = frac * 10U + static_cast<std::uint64_t>(*p - '0');
    ++p;
    if (static_cast<std::size_t>(p - f0) > kMaxFractionDigits) return ParseError::kBadTimestamp;
  }
  nsec_digits = static_cast<std::size_t>(p - f0);
  if (nsec_digits == 0 || p == end || *p != ')') return ParseError::kBadTimestamp;
  ++p;
  for (std::size_t d = nsec_digits; d < kNsDigits; ++d) frac *= 10U;
  out.time_ns = static_cast<std::int64_t>(sec) * kNsPerS + static_cast<std::int64_t>(frac);

  // IFACE
  if (p == end || !is_space(*p)) return ParseError::kMissingIface;
  while (p < end && is_space(*p)) ++p;
  const char* i0 = p;
  while (p < end && !is_space(*p)) ++p;
  if (p == i0) return ParseError::kMissingIface;
  if (static_cast<std::size_t>(p - i0) > kMaxIfaceChars) return ParseError::kIfaceTooLong;
  out.iface = std::string_view(i0, static_cast<std::size_t>(p - i0));

  // ID#
  if (p == end) return ParseError::kBadId;
  while (p < end && is_space(*p)) ++p;
  const char* id0 = p;
  while (p < end && *p != '#' && !is_space(*p)) ++p;
  const std::size_t id_len = static_cast<std::size_t>(p - id0);
  if (p == end || *p != '#') {
    if (id_len == 3 || id_len == 8) return ParseError::kMissingHash;
    return id_len == 0 ? ParseError::kBadId : ParseError::kBadId;
  }
  std::uint32_t raw_id = 0;
  if ((id_len != 3 && id_len != 8) || !parse_hex_fixed(id0, id_len, raw_id)) return ParseError::kBadId;
  ++p;  // '#'
  hal::CanFrame& f = out.frame;
  f = hal::CanFrame{};
  if (id_len == 3) {
    if (raw_id > hal::CanFrame::kStdIdMask) return ParseError::kBadId;
    f.id = raw_id;
  } else if ((raw_id & kErrFlag) != 0U) {
    if ((raw_id & (kEffFlag | kRtrFlag)) != 0U) return ParseError::kBadId;
    // Error class bits (linux/can/error.h) all fit in 11 bits; CanFrame::valid() requires it.
    if ((raw_id & ~kErrFlag) > hal::CanFrame::kStdIdMask) return ParseError::kBadId;
    f.error = true;
    f.extended = false;
    f.id = raw_id & hal::CanFrame::kExtIdMask;
  } else {
    if ((raw_id & ~hal::CanFrame::kExtIdMask) != 0U) return ParseError::kBadId;
    f.extended = true;
    f.id = raw_id;
  }
  if (p < end && *p == '#') return ParseError::kCanFdUnsupported;

  if (p < end && (*p == 'R' || *p == 'r')) {
    if (f.error) return ParseError::kBadData;
    ++p;
    f.rtr = true;
    if (p < end && !is_space(*p)) {
      if (*p < '0' || *p > '8') return ParseError::kBadRtrDlc;
      f.dlc = static_cast<std::uint8_t>(*p - '0');
      ++p;
      if (p < end && !is_space(*p)) return ParseError::kBadRtrDlc;
    }
  } else {
    std::uint8_t n = 0;
    while (p < end && !is_space(*p)) {
      if (*p == '.') {
        ++p;
        continue;
      }
      if (p + 1 >= end) return ParseError::kBadData;
      const std::uint8_t hi = hex_value(p[0]);
      const std::uint8_t lo = hex_value(p[1]);
      if (hi == 0xFF || lo == 0xFF) return ParseError::kBadData;
      if (n == hal::CanFrame::kMaxDlc) return ParseError::kDataTooLong;
      f.data[n++] = static_cast<std::uint8_t>((hi << 4U) | lo);
      p += 2;
    }
    f.dlc = n;
  }
  // Optional trailing direction marker of newer candump versions (" R" / " T"), then nothing.
  while (p < end && is_space(*p)) ++p;
  if (p < end && (*p == 'R' || *p == 'T') && (p + 1 == end || is_space(p[1]))) {
    ++p;
    while (p < end && is_space(*p)) ++p;
  }
  if (p != end) return ParseError::kTrailingGarbage;
  return ParseError::kOk;
}

std::size_t format_candump_line(char* buf, std::int64_t time_ns, std::string_view iface, const hal::CanFrame& frame) {
  char* p = buf;
  if (time_ns < 0) time_ns = 0;
  const auto sec = static_cast<std::uint64_t>(time_ns / kNsPerS);
  const auto usec = static_cast<std::uint64_t>((time_ns % kNsPerS) / kNsPerUs);
  *p++ = '(';
  p += put_decimal(p, sec, kSecondsDigits);
  *p++ = '.';
  // six fraction digits, always
  {
    std::uint64_t u = usec;
    for (int i = 5; i >= 0; --i) {
      p[i] = static_cast<char>('0' + u % 10U);
      u /= 10U;
    }
  }
  p += 6;
  *p++ = ')';
  *p++ = ' ';
  const std::size_t ilen = iface.size() < kMaxIfaceChars ? iface.size() : kMaxIfaceChars;
  if (ilen == 0) {
    *p++ = '-';
  } else {
    std::memcpy(p, iface.data(), ilen);
    p += ilen;
  }
  *p++ = ' ';
  const std::uint32_t id = socketcan_id(frame);
  if (frame.error || frame.extended) {
    const std::uint32_t v = frame.error ? id : (id & hal::CanFrame::kExtIdMask);
    for (int i = 7; i >= 0; --i) {
      p[i] = kHexUpper[(v >> (4 * (7 - i))) & 0xFU];
    }
    p += 8;
  } else {
    const std::uint32_t v = id & hal::CanFrame::kStdIdMask;
    p[0] = kHexUpper[(v >> 8U) & 0xFU];
    p[1] = kHexUpper[(v >> 4U) & 0xFU];
    p[2] = kHexUpper[v & 0xFU];
    p += 3;
  }
  *p++ = '#';
  const std::uint8_t dlc = frame.dlc <= hal::CanFrame::kMaxDlc ? frame.dlc : hal::CanFrame::kMaxDlc;
  if (frame.rtr && !frame.error) {
    *p++ = 'R';
    if (dlc != 0U) *p++ = kHexUpper[dlc];  // lib.c: a non-zero CAN 2.0 DLC is printed after R
  } else {
    for (std::uint8_t i = 0; i < dlc; ++i) {
      *p++ = kHexUpper[frame.data[i] >> 4U];
      *p++ = kHexUpper[frame.data[i] & 0xFU];
    }
  }
  *p++ = '\n';
  return static_cast<std::size_t>(p - buf);
}

// ---------------------------------------------------------------------------------------------
// LogReader

LogReader::~LogReader() {
  close();
  std::free(chunk_);
}

void LogReader::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  data_ = nullptr;
  size_ = 0;
}

bool LogReader::open(const std::string& path, bool lenient) {
  close();
  path_ = path;
  lenient_ = lenient;
  io_error_.clear();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    io_error_ = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    io_error_ = path + ": cannot stat: " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  if (S_ISDIR(st.st_mode)) {
    io_error_ = path + ": is a directory, not a log file";
    ::close(fd);
    return false;
  }
  if (chunk_ == nullptr) {
    chunk_ = static_cast<char*>(std::malloc(kChunkBytes));
    if (chunk_ == nullptr) {
      io_error_ = path + ": out of memory";
      ::close(fd);
      return false;
    }
  }
  (void)::posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
  fd_ = fd;
  data_ = chunk_;
  rewind();
  return true;
}

void LogReader::open_buffer(std::string_view text, bool lenient) {
  close();
  path_ = "<buffer>";
  lenient_ = lenient;
  io_error_.clear();
  data_ = text.data();
  size_ = text.size();
  rewind();
}

void LogReader::rewind() {
  begin_ = 0;
  end_ = 0;
  read_total_ = 0;
  eof_ = false;
  skipping_long_ = false;
  finished_ = false;
  if (fd_ >= 0) {
    struct stat st {};
    size_ = ::fstat(fd_, &st) == 0 ? static_cast<std::size_t>(st.st_size) : 0;
    if (::lseek(fd_, 0, SEEK_SET) != 0) io_error_ = path_ + ": cannot seek: " + std::strerror(errno);
  } else {
    end_ = size_;
    eof_ = true;
  }
  line_no_ = 0;
  error_ = ParseError::kOk;
  error_line_ = 0;
  error_text_.clear();
  skipped_ = 0;
  skipped_fd_ = 0;
  first_skipped_line_ = 0;
  first_skipped_error_ = ParseError::kOk;
  ignored_ = 0;
  text_lines_ = 0;
  frames_ = 0;
}

bool LogReader::refill() {
  if (fd_ < 0 || eof_ || !io_error_.empty()) return false;
  // Keep the unscanned tail (a partial line) at the front of the chunk.
  const std::size_t keep = end_ - begin_;
  if (keep != 0 && begin_ != 0) std::memmove(chunk_, chunk_ + begin_, keep);
  begin_ = 0;
  end_ = keep;
  for (;;) {
    const ssize_t n = ::read(fd_, chunk_ + end_, kChunkBytes - end_);
    if (n < 0) {
      if (errno == EINTR) continue;
      io_error_ = path_ + ": read failed: " + std::strerror(errno);
      return false;
    }
    if (n == 0) {
      eof_ = true;
      if (read_total_ < size_) {
        io_error_ = path_ + ": the file was truncated while it was read (" + std::to_string(size_) +
                    " bytes at open, only " + std::to_string(read_total_) + " left)";
      }
      return false;
    }
    read_total_ += static_cast<std::size_t>(n);
    end_ += static_cast<std::size_t>(n);
    return true;
  }
}

bool LogReader::fail_line(ParseError e, std::string_view line) {
  if (lenient_) {
    if (e == ParseError::kCanFdUnsupported) {
      ++skipped_fd_;
      return true;
    }
    if (skipped_ == 0) {
      first_skipped_line_ = line_no_;
      first_skipped_error_ = e;
    }
    ++skipped_;
    return true;
  }
  error_ = e;
  error_line_ = line_no_;
  constexpr std::size_t kShownChars = 120;
  error_text_.assign(line.substr(0, kShownChars));
  return false;
}

void LogReader::finish() {
  if (finished_) return;
  finished_ = true;
  if (io_error_.empty() && error_ == ParseError::kOk && frames_ == 0 && text_lines_ != 0 && skipped_ == 0 &&
      skipped_fd_ == 0) {
    error_ = ParseError::kNoFrames;
    error_line_ = 0;
  }
}

bool LogReader::next(LogRecord& out) {
  if (error_ != ParseError::kOk || !io_error_.empty() || data_ == nullptr) return false;
  for (;;) {
    const char* begin = data_ + begin_;
    const std::size_t left = end_ - begin_;
    const void* nl = std::memchr(begin, '\n', left);
    std::size_t len = 0;
    if (nl != nullptr) {
      len = static_cast<std::size_t>(static_cast<const char*>(nl) - begin);
      begin_ += len + 1;
    } else if (!eof_ && left < kMaxLineBytes) {
      if (refill()) continue;
      if (!io_error_.empty()) return false;
      if (end_ == begin_) {
        finish();
        return false;
      }
      len = end_ - begin_;  // the last line has no '\n'
      begin = data_ + begin_;
      begin_ = end_;
    } else if (left == 0) {
      if (!io_error_.empty()) return false;
      finish();
      return false;
    } else if (left >= kMaxLineBytes) {
      // A line longer than any frame line: malformed. Skip to its end.
      if (!skipping_long_) {
        ++line_no_;
        ++text_lines_;
        skipping_long_ = true;
        if (!fail_line(ParseError::kLineTooLong, std::string_view(begin, left))) return false;
      }
      begin_ = end_;
      if (!refill()) {
        if (!io_error_.empty()) return false;
        finish();
        return false;
      }
      continue;
    } else {
      len = left;  // the last line (eof) has no '\n'
      begin_ = end_;
    }
    if (skipping_long_) {  // the end of an over-long line
      skipping_long_ = false;
      continue;
    }
    ++line_no_;
    const std::string_view line(begin, len);
    const ParseError e = parse_candump_line(line, out);
    if (e == ParseError::kOk) {
      out.line = line_no_;
      ++frames_;
      return true;
    }
    if (e == ParseError::kNotAFrame) {
      ++ignored_;
      std::size_t i = 0;
      while (i < len && (is_space(line[i]) || line[i] == '\r')) ++i;
      if (i < len && line[i] != '#') ++text_lines_;
      continue;
    }
    ++text_lines_;
    if (!fail_line(e, line)) return false;
  }
}

std::string LogReader::error_message() const {
  if (!io_error_.empty()) return io_error_;
  if (error_ == ParseError::kOk) return {};
  if (error_ == ParseError::kNoFrames) {
    return path_ + ": no line is a frame of a candump -L log, expected '(SECONDS.MICROSECONDS) IFACE ID#DATA' (" +
           std::to_string(ignored_) + " text lines ignored; plain `candump` output? record with `candump -L`)";
  }
  std::string m = path_ + ":" + std::to_string(error_line_) + ": " + to_string(error_) + ": '";
  for (char c : error_text_) {
    m += (static_cast<unsigned char>(c) < 0x20U || static_cast<unsigned char>(c) >= 0x7FU) ? '?' : c;
  }
  m += "'";
  return m;
}

// ---------------------------------------------------------------------------------------------
// FileSink

FileSink::~FileSink() {
  close();
  std::free(buf_);
  std::free(rec_ends_);
}

std::string FileSink::check_writable(const std::string& path) {
  if (path == "-") return {};
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return path + ": is a directory";
    const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) return path + ": cannot write: " + std::strerror(errno);
    ::close(fd);
    return {};
  }
  if (errno != ENOENT) return path + ": " + std::strerror(errno);
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  if (::access(dir.c_str(), W_OK | X_OK) != 0) return path + ": cannot create: " + dir + ": " + std::strerror(errno);
  return {};
}

bool FileSink::open(const std::string& path) {
  close();
  error_.clear();
  failed_ = false;
  records_written_ = 0;
  file_bytes_ = 0;
  n_recs_ = 0;
  path_ = path;
  if (buf_ == nullptr) {
    buf_ = static_cast<char*>(std::malloc(kBufferBytes));
    rec_ends_ = static_cast<std::size_t*>(std::malloc(kMaxRecords * sizeof(std::size_t)));
    if (buf_ == nullptr || rec_ends_ == nullptr) {
      error_ = "out of memory";
      return false;
    }
  }
  if (path == "-") {
    fd_ = STDOUT_FILENO;
    owns_fd_ = false;
  } else {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    owns_fd_ = true;
    if (fd_ < 0) {
      error_ = path + ": cannot create: " + std::strerror(errno);
      return false;
    }
  }
  used_ = 0;
  return true;
}

char* FileSink::reserve(std::size_t n) {
  if (used_ + n > kBufferBytes || n_recs_ == kMaxRecords) flush();
  return buf_ + used_;
}

void FileSink::append(const void* bytes, std::size_t n) {
  char* p = reserve(n);
  std::memcpy(p, bytes, n);
  used_ += n;
  // Not a record, but a boundary the file may be cut back to: stored with the mark, not counted.
  rec_ends_[n_recs_++] = used_ | kAppendMark;
}

bool FileSink::flush() {
  if (failed_ || fd_ < 0) {
    used_ = 0;
    n_recs_ = 0;
    return !failed_;
  }
  std::size_t off = 0;
  int err = 0;
  while (off < used_) {
    const ssize_t w = ::write(fd_, buf_ + off, used_ - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      err = errno;
      break;
    }
    if (w == 0) {
      err = EIO;
      break;
    }
    off += static_cast<std::size_t>(w);
  }
  // Count the records (and boundaries) that reached the file completely.
  std::size_t last_boundary = 0;
  for (std::size_t i = 0; i < n_recs_; ++i) {
    const std::size_t end = rec_ends_[i] & ~kAppendMark;
    if (end > off) break;
    if ((rec_ends_[i] & kAppendMark) == 0) ++records_written_;
    last_boundary = end;
  }
  if (err == 0) {
    file_bytes_ += used_;
  } else {
    failed_ = true;
    error_ = (path_ == "-" ? std::string("stdout") : path_) + ": write failed: " + std::strerror(err);
    file_bytes_ += last_boundary;
    // Never leave a partial record at the end of the file (regular files; /dev/full & co. cannot be cut).
    if (off != last_boundary && owns_fd_) (void)::ftruncate(fd_, static_cast<off_t>(file_bytes_));
  }
  used_ = 0;
  n_recs_ = 0;
  return err == 0;
}

bool FileSink::close() {
  if (fd_ < 0) return !failed_;
  bool ok = flush();
  if (owns_fd_ && ::close(fd_) != 0 && ok) {
    error_ = path_ + ": close failed: " + std::strerror(errno);
    failed_ = true;
    ok = false;
  }
  fd_ = -1;
  return ok && !failed_;
}

void CandumpWriter::comment(std::string_view text) {
  sink_.append("# ", 2);
  sink_.append(text.data(), text.size());
  sink_.append("\n", 1);
}

// ---------------------------------------------------------------------------------------------
// PcapWriter

namespace {
void put_u32_native(char* p, std::uint32_t v) { std::memcpy(p, &v, 4); }
void put_u16_native(char* p, std::uint16_t v) { std::memcpy(p, &v, 2); }
}  // namespace

bool PcapWriter::open(const std::string& path) {
  if (!sink_.open(path)) return false;
  char h[24];
  constexpr std::uint16_t kVersionMajor = 2;
  constexpr std::uint16_t kVersionMinor = 4;
  constexpr std::uint32_t kSnapLen = 65535;
  put_u32_native(h + 0, kMagicNanoseconds);  // written in host order; readers detect the byte order
  put_u16_native(h + 4, kVersionMajor);
  put_u16_native(h + 6, kVersionMinor);
  put_u32_native(h + 8, 0);   // thiszone
  put_u32_native(h + 12, 0);  // sigfigs
  put_u32_native(h + 16, kSnapLen);
  put_u32_native(h + 20, kLinkTypeCanSocketCan);
  sink_.append(h, sizeof h);
  return true;
}

void PcapWriter::write(std::int64_t time_ns, const hal::CanFrame& frame) {
  constexpr std::size_t kHeaderBytes = 16;
  char* p = sink_.reserve(kHeaderBytes + kRecordBytes);
  if (time_ns < 0) time_ns = 0;
  put_u32_native(p + 0, static_cast<std::uint32_t>(time_ns / kNsPerS));
  put_u32_native(p + 4, static_cast<std::uint32_t>(time_ns % kNsPerS));
  put_u32_native(p + 8, kRecordBytes);
  put_u32_native(p + 12, kRecordBytes);
  char* r = p + kHeaderBytes;
  const std::uint32_t id = socketcan_id(frame);
  r[0] = static_cast<char>((id >> 24U) & 0xFFU);  // big-endian (network order) in LINKTYPE_CAN_SOCKETCAN
  r[1] = static_cast<char>((id >> 16U) & 0xFFU);
  r[2] = static_cast<char>((id >> 8U) & 0xFFU);
  r[3] = static_cast<char>(id & 0xFFU);
  const std::uint8_t dlc = frame.dlc <= hal::CanFrame::kMaxDlc ? frame.dlc : hal::CanFrame::kMaxDlc;
  r[4] = static_cast<char>(dlc);
  r[5] = 0;  // FD flags
  r[6] = 0;  // reserved
  r[7] = 0;  // reserved (len8_dlc)
  std::memset(r + 8, 0, 8);
  if (!frame.rtr || frame.error) std::memcpy(r + 8, frame.data.data(), dlc);
  sink_.commit(kHeaderBytes + kRecordBytes);
}

// ---- PcapReader -------------------------------------------------------------------------------------
namespace {
constexpr std::uint32_t kPcapMagicMicro = 0xA1B2C3D4U;
constexpr std::uint32_t kPcapngShb = 0x0A0D0D0AU;  // pcapng Section Header Block type (palindrome)
constexpr std::uint32_t kPcapngByteOrderMagic = 0x1A2B3C4DU;
constexpr std::uint32_t kPcapngMaxBlock = 1U << 20;  // larger is corrupt for a CAN capture
std::uint32_t get_u32(const unsigned char* p, bool swap) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, 4);
  return swap ? __builtin_bswap32(v) : v;
}
std::uint32_t get_u16(const unsigned char* p, bool swap) {
  std::uint16_t v = 0;
  std::memcpy(&v, p, 2);
  return swap ? __builtin_bswap16(v) : v;
}
}  // namespace

PcapReader::~PcapReader() {
  if (f_ != nullptr) std::fclose(f_);
}

bool PcapReader::fail(const std::string& why) {
  error_ = path_ + ": " + why;
  return false;
}

bool PcapReader::looks_like_pcap(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  unsigned char m[4];
  const bool got = std::fread(m, 1, 4, f) == 4;
  std::fclose(f);
  if (!got) return false;
  const std::uint32_t v = get_u32(m, false);
  for (std::uint32_t magic : {kPcapMagicMicro, PcapWriter::kMagicNanoseconds, kPcapngShb}) {
    if (v == magic || v == __builtin_bswap32(magic)) return true;
  }
  return false;
}

bool PcapReader::open(const std::string& path) {
  path_ = path;
  f_ = std::fopen(path.c_str(), "rb");
  if (f_ == nullptr) return fail(std::string("cannot open: ") + std::strerror(errno));
  (void)std::setvbuf(f_, nullptr, _IOFBF, std::size_t{1} << 20);  // 1 MiB reads
  unsigned char shb[12];
  if (std::fread(shb, 1, sizeof shb, f_) == sizeof shb && get_u32(shb, false) == kPcapngShb) {
    // pcapng (IETF draft-ietf-opsawg-pcapng): Section Header Block = type, total length, byte-order magic
    // 0x1A2B3C4D (in the writer's order), version, section length, options, total length.
    pcapng_ = true;
    const std::uint32_t bom = get_u32(shb + 8, false);
    if (bom == kPcapngByteOrderMagic) {
      swap_ = false;
    } else if (bom == __builtin_bswap32(kPcapngByteOrderMagic)) {
      swap_ = true;
    } else {
      return fail("pcapng: bad byte-order magic in the section header");
    }
    const std::uint32_t total = get_u32(shb + 4, swap_);
    if (total < 28 || total % 4 != 0 || total > kPcapngMaxBlock) return fail("pcapng: bad section header length");
    if (std::fseek(f_, static_cast<long>(total), SEEK_SET) != 0) return fail("pcapng: truncated section header");
    offset_ = total;
    return true;
  }
  if (std::fseek(f_, 0, SEEK_SET) != 0) return fail("cannot seek");
  unsigned char h[24];
  if (std::fread(h, 1, sizeof h, f_) != sizeof h) return fail("not a pcap file (shorter than its 24-byte header)");
  const std::uint32_t magic = get_u32(h, false);
  if (magic == kPcapMagicMicro || magic == PcapWriter::kMagicNanoseconds) {
    swap_ = false;
  } else if (magic == __builtin_bswap32(kPcapMagicMicro) || magic == __builtin_bswap32(PcapWriter::kMagicNanoseconds)) {
    swap_ = true;
  } else {
    return fail("not a pcap or pcapng file (bad magic number)");
  }
  nanos_ = get_u32(h, swap_) == PcapWriter::kMagicNanoseconds;
  const std::uint32_t link = get_u32(h + 20, swap_) & 0xFFFFU;
  if (link != PcapWriter::kLinkTypeCanSocketCan) {
    return fail("link type " + std::to_string(link) + ", expected 227 (LINKTYPE_CAN_SOCKETCAN)");
  }
  offset_ = sizeof h;
  return true;
}

bool PcapReader::decode_record(const unsigned char* r, std::uint32_t caplen, std::uint32_t len,
                               const std::string& where, hal::CanFrame& out) {
  if (caplen != len || caplen < 8)
    return fail(where + "cut-off or short CAN record (" + std::to_string(caplen) + " bytes)");
  std::uint32_t id = (std::uint32_t{r[0]} << 24U) | (std::uint32_t{r[1]} << 16U) | (std::uint32_t{r[2]} << 8U) | r[3];
  // What SocketCAN can deliver: a 29-bit id (EFF), an 11-bit id (bits 11-28 clear) or an error frame (ERR,
  // no EFF, its class bits below bit 12). Anything else is an id the writer put in its host (little-endian)
  // order: read swapped when that reading is one of these.
  constexpr std::uint32_t kErrClassBits = 0x00000FFFU;
  const auto plausible = [](std::uint32_t v) {
    if ((v & kErrFlag) != 0) return (v & kEffFlag) == 0 && (v & hal::CanFrame::kExtIdMask & ~kErrClassBits) == 0;
    if ((v & kEffFlag) != 0) return true;
    return (v & hal::CanFrame::kExtIdMask & ~hal::CanFrame::kStdIdMask) == 0;
  };
  if (!plausible(id) && plausible(__builtin_bswap32(id))) {
    id = __builtin_bswap32(id);
    ++byte_swapped_;
  }
  const std::uint8_t dlc = r[4];
  if (caplen > PcapWriter::kRecordBytes || (r[5] & 0x04U) != 0) {  // CANFD_FDF, or a CAN FD sized record
    return fail(where + "unsupported (CAN FD)");
  }
  if (dlc > hal::CanFrame::kMaxDlc) return fail(where + "data length " + std::to_string(dlc) + " > 8");
  hal::CanFrame f{};
  f.error = (id & kErrFlag) != 0;
  f.extended = !f.error && (id & kEffFlag) != 0;
  f.rtr = !f.error && (id & kRtrFlag) != 0;
  f.id = f.error ? (id & hal::CanFrame::kExtIdMask)
                 : (id & (f.extended ? hal::CanFrame::kExtIdMask : hal::CanFrame::kStdIdMask));
  f.dlc = dlc;
  const std::size_t have = caplen > 8 ? caplen - 8 : 0;
  if (!f.rtr || f.error) {
    if (have < dlc) return fail(where + "record shorter than its data length");
    std::memcpy(f.data.data(), r + 8, dlc);
  }
  out = f;
  return true;
}

// pcapng blocks: Interface Description (1: link type, if_tsresol option 9), Enhanced Packet (6); every
// other block (name resolution, statistics, a further section header, custom) is skipped by its length.
bool PcapReader::next_pcapng(hal::CanFrame& out, std::int64_t& time_ns) {
  constexpr std::uint32_t kIdb = 1, kEpb = 6;
  for (;;) {
    unsigned char bh[8];
    const std::string where = "block at byte " + std::to_string(offset_) + ": ";
    const std::size_t got = std::fread(bh, 1, sizeof bh, f_);
    if (got == 0) {
      if (std::ferror(f_) != 0) return fail(where + "read error");
      return false;  // clean end
    }
    if (got != sizeof bh) return fail(where + "truncated block header");
    const std::uint32_t type = get_u32(bh, swap_);
    const std::uint32_t total = get_u32(bh + 4, swap_);
    if (total < 12 || total % 4 != 0 || total > kPcapngMaxBlock)
      return fail(where + "bad block length " + std::to_string(total));
    if (type == kPcapngShb) return fail(where + "a second section (not supported)");
    const std::uint32_t body_len = total - 12;
    if (type != kIdb && type != kEpb) {
      if (std::fseek(f_, static_cast<long>(body_len + 4), SEEK_CUR) != 0) return fail(where + "truncated block");
      offset_ += total;
      continue;
    }
    std::vector<unsigned char> body(body_len + 4);
    if (std::fread(body.data(), 1, body.size(), f_) != body.size()) return fail(where + "truncated block");
    offset_ += total;
    if (get_u32(body.data() + body_len, swap_) != total) return fail(where + "block lengths differ");
    if (type == kIdb) {
      if (body_len < 8) return fail(where + "short interface description");
      const std::uint32_t link = get_u32(body.data(), swap_) & 0xFFFFU;
      if (link != PcapWriter::kLinkTypeCanSocketCan) {
        return fail(where + "interface " + std::to_string(ifaces_.size()) + ": link type " + std::to_string(link) +
                    ", expected 227 (LINKTYPE_CAN_SOCKETCAN)");
      }
      std::uint64_t unit_ns = 1000;  // default if_tsresol 6: microseconds
      std::size_t o = 8;
      while (o + 4 <= body_len) {
        const std::uint32_t code = get_u16(body.data() + o, swap_);
        const std::uint32_t olen = get_u16(body.data() + o + 2, swap_);
        if (code == 0) break;  // opt_endofopt
        if (o + 4 + olen > body_len) return fail(where + "interface option beyond the block");
        if (code == 9 && olen >= 1) {  // if_tsresol: 10^-v (bit 7 clear) or 2^-v
          const unsigned v = body[o + 4];
          if ((v & 0x80U) != 0U || v > 9) return fail(where + "if_tsresol " + std::to_string(v) + " not supported");
          unit_ns = 1;
          for (unsigned d = v; d < 9; ++d) unit_ns *= 10U;
        }
        o += 4 + ((olen + 3U) & ~3U);
      }
      ifaces_.emplace_back(link, unit_ns);
      continue;
    }
    // Enhanced Packet Block: interface id, timestamp high/low (in the interface's units), caplen, len, data.
    if (body_len < 20) return fail(where + "short packet block");
    const std::uint32_t ifc = get_u32(body.data(), swap_);
    if (ifc >= ifaces_.size()) return fail(where + "packet of an undeclared interface " + std::to_string(ifc));
    const std::uint64_t ts = (std::uint64_t{get_u32(body.data() + 4, swap_)} << 32U) | get_u32(body.data() + 8, swap_);
    const std::uint32_t caplen = get_u32(body.data() + 12, swap_);
    const std::uint32_t len = get_u32(body.data() + 16, swap_);
    if (caplen > body_len - 20) return fail(where + "packet beyond its block");
    hal::CanFrame f{};
    const std::string rec_where =
        "record " + std::to_string(records_ + 1) + " (" + where.substr(0, where.size() - 2) + "): ";
    if (!decode_record(body.data() + 20, caplen, len, rec_where, f)) return false;
    time_ns = static_cast<std::int64_t>(ts * ifaces_[ifc].second);
    f.timestamp_ns = time_ns;
    out = f;
    ++records_;
    return true;
  }
}

bool PcapReader::next(hal::CanFrame& out, std::int64_t& time_ns) {
  if (f_ == nullptr || failed()) return false;
  if (pcapng_) return next_pcapng(out, time_ns);
  constexpr std::size_t kRecHeader = 16;
  constexpr std::uint32_t kMaxCaplen = 256;  // a CAN FD record is 72 bytes; larger is corrupt
  unsigned char h[kRecHeader];
  const std::size_t got = std::fread(h, 1, kRecHeader, f_);
  const std::string where = "record " + std::to_string(records_ + 1) + " (byte " + std::to_string(offset_) + "): ";
  if (got == 0) {
    if (std::ferror(f_) != 0) return fail(where + "read error");
    return false;  // clean end
  }
  if (got != kRecHeader) return fail(where + "truncated record header");
  const std::uint32_t sec = get_u32(h, swap_);
  const std::uint32_t frac = get_u32(h + 4, swap_);
  const std::uint32_t caplen = get_u32(h + 8, swap_);
  const std::uint32_t len = get_u32(h + 12, swap_);
  if (caplen > kMaxCaplen) return fail(where + "record length " + std::to_string(caplen) + " is not a CAN frame");
  unsigned char r[kMaxCaplen];
  if (std::fread(r, 1, caplen, f_) != caplen) return fail(where + "truncated record");
  offset_ += kRecHeader + caplen;
  hal::CanFrame f{};
  if (!decode_record(r, caplen, len, where, f)) return false;
  time_ns = static_cast<std::int64_t>(sec) * kNsPerS + static_cast<std::int64_t>(nanos_ ? frac : frac * 1000ULL);
  f.timestamp_ns = time_ns;
  out = f;
  ++records_;
  return true;
}

}  // namespace wmr::tools::canlog
