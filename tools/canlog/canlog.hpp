// canlog: CAN log formats for recording and replay (host-only).
//  - candump -L text logs, exactly as can-utils' candump writes them (lib.c conventions):
//      (SSSSSSSSSS.UUUUUU) IFACE ID#DATA
//    10-digit zero-padded seconds, 6 fraction digits (the parser also accepts 9), uppercase hex,
//    3-digit standard / 8-digit extended ids, `123#R` / `123#R3` remote frames, error frames as an
//    8-digit id carrying the CAN_ERR_FLAG 0x20000000 (payload always 8 bytes, CAN_ERR_DLC).
//    Leading blanks are skipped. Blank lines and lines starting with '#' are comments; other lines not
//    starting with '(' (e.g. plain `candump` output without -L) are ignored and counted, like canplayer
//    does, but a file with text lines and not a single frame line is an error (kNoFrames).
//  - pcap files with link type 227 (LINKTYPE_CAN_SOCKETCAN), what Wireshark/tshark decode as CAN.
// The reader reads the file in bounded chunks (kChunkBytes; memory O(1) in the log size, no mmap: a file
// truncated while it is read is a clear error, never SIGBUS) with hand-rolled scanning: no iostreams, no
// allocation per frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hal/can/can_frame.hpp"

namespace wmr::tools::canlog {

// can-utils / SocketCAN id flag bits (linux/can.h), used on the text and pcap wire formats only.
inline constexpr std::uint32_t kEffFlag = 0x80000000U;  // extended frame format
inline constexpr std::uint32_t kRtrFlag = 0x40000000U;  // remote transmission request
inline constexpr std::uint32_t kErrFlag = 0x20000000U;  // error frame
inline constexpr std::uint8_t kErrDlc = 8;              // CAN_ERR_DLC: error frames carry 8 bytes

// Longest line format_candump_line() can produce, including the '\n':
// "(" 20 "." 9 ") " iface(<= kMaxIfaceChars) " " 8 "#" 16 "\n".
inline constexpr std::size_t kMaxIfaceChars = 31;
inline constexpr std::size_t kMaxLineChars = 1 + 20 + 1 + 9 + 2 + kMaxIfaceChars + 1 + 8 + 1 + 16 + 1;

// One frame of a log: the frame, the interface it was seen on and its timestamp.
struct LogRecord {
  hal::CanFrame frame{};
  std::string_view iface{};  // points into the reader's buffer: valid until its next call of next()
  std::int64_t time_ns = 0;  // timestamp from the log (seconds since the epoch for candump), ns
  std::size_t line = 0;      // 1-based line number in the file
};

enum class ParseError : std::uint8_t {
  kOk = 0,
  kNotAFrame,         // the line does not start with '(' (comment / empty): ignored, not an error
  kBadTimestamp,      // "(SECONDS.FRACTION)" malformed (fraction must have 6 or 9 digits)
  kMissingIface,      // no interface name after the timestamp
  kIfaceTooLong,      // interface name longer than kMaxIfaceChars
  kBadId,             // id is not 3 (standard) or 8 (extended) hex digits, or out of range
  kMissingHash,       // no '#' after the id
  kCanFdUnsupported,  // "ID##..." CAN FD frame: classic CAN only here
  kBadData,           // data is not hex byte pairs (optionally '.'-separated)
  kDataTooLong,       // more than 8 data bytes
  kBadRtrDlc,         // "ID#R<dlc>": dlc is not a single digit 0..8
  kTrailingGarbage,   // unexpected characters after the frame
  kLineTooLong,       // a line longer than LogReader::kMaxLineBytes (reader only)
  kNoFrames,          // the file has text lines but none is a candump -L frame (reader only, at the end)
};

[[nodiscard]] const char* to_string(ParseError e);

// Parses one line (without its '\n'; a trailing '\r' is tolerated). On kOk `out` is filled
// (out.line is left untouched). Never reads outside `line`.
[[nodiscard]] ParseError parse_candump_line(std::string_view line, LogRecord& out);

// Formats one candump -L line (with '\n') into buf, which must hold kMaxLineChars bytes.
// Returns the number of characters written. time_ns < 0 is clamped to 0. The interface name is
// cut at kMaxIfaceChars. Invalid frames (dlc > 8, id out of range) are clamped to valid values.
[[nodiscard]] std::size_t format_candump_line(char* buf, std::int64_t time_ns, std::string_view iface,
                                              const hal::CanFrame& frame);

// SocketCAN-style 32-bit id with EFF/RTR/ERR flags (what candump and pcap carry).
[[nodiscard]] std::uint32_t socketcan_id(const hal::CanFrame& frame);

// candump log reader (chunked reads of a file, or a caller's buffer). Usage:
//   LogReader r; if (!r.open(path)) { print r.error_message(); }
//   LogRecord rec; while (r.next(rec)) { ... }   if (r.failed()) { print r.error_message(); }
class LogReader {
 public:
  LogReader() = default;
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;
  ~LogReader();

  static constexpr std::size_t kChunkBytes = std::size_t{1} << 20;  // read(2) size and buffer size
  static constexpr std::size_t kMaxLineBytes = 4096;                // longer lines are malformed

  // lenient: malformed lines are skipped and counted instead of stopping the read.
  [[nodiscard]] bool open(const std::string& path, bool lenient = false);
  // Reads from a caller-owned buffer (not copied; must outlive the reader).
  void open_buffer(std::string_view text, bool lenient = false);

  // Next frame; false at the end of the file or on the first error (non-lenient).
  [[nodiscard]] bool next(LogRecord& out);
  // Back to the first line (for --loop); counters restart.
  void rewind();

  [[nodiscard]] bool failed() const { return error_ != ParseError::kOk || !io_error_.empty(); }
  [[nodiscard]] ParseError error() const { return error_; }
  [[nodiscard]] std::size_t error_line() const { return error_line_; }
  // "path:LINE: <reason>: '<line text>'" or the I/O error.
  [[nodiscard]] std::string error_message() const;
  [[nodiscard]] std::size_t skipped_lines() const { return skipped_; }      // malformed, lenient mode
  [[nodiscard]] std::size_t skipped_can_fd() const { return skipped_fd_; }  // CAN FD frames, lenient mode
  [[nodiscard]] std::size_t first_skipped_line() const { return first_skipped_line_; }
  [[nodiscard]] ParseError first_skipped_error() const { return first_skipped_error_; }
  [[nodiscard]] std::size_t ignored_lines() const { return ignored_; }  // comments, empty, non-frame text
  [[nodiscard]] std::size_t frames_read() const { return frames_; }
  [[nodiscard]] std::size_t size_bytes() const { return size_; }  // at open / rewind

 private:
  void close();
  bool refill();  // reads the next chunk; false at the end of the file or on an I/O error
  bool fail_line(ParseError e, std::string_view line);
  void finish();  // end of input: the kNoFrames check

  int fd_ = -1;
  char* chunk_ = nullptr;       // kChunkBytes, file mode
  const char* data_ = nullptr;  // the bytes being scanned: chunk_ or the caller's buffer
  std::size_t size_ = 0;        // file: size at open; buffer: its size
  std::size_t begin_ = 0;       // first unscanned byte in data_
  std::size_t end_ = 0;         // end of valid bytes in data_
  std::size_t read_total_ = 0;  // file bytes read so far in this pass
  bool eof_ = false;
  bool skipping_long_ = false;  // inside a line longer than kMaxLineBytes
  bool finished_ = false;
  std::size_t text_lines_ = 0;  // lines that are neither blank nor '#' comments
  std::size_t frames_ = 0;
  std::size_t skipped_fd_ = 0;
  std::size_t line_no_ = 0;
  bool lenient_ = false;
  std::string path_;
  ParseError error_ = ParseError::kOk;
  std::size_t error_line_ = 0;
  std::string error_text_;
  std::string io_error_;
  std::size_t skipped_ = 0;
  std::size_t first_skipped_line_ = 0;
  ParseError first_skipped_error_ = ParseError::kOk;
  std::size_t ignored_ = 0;
};

// Buffered file sink: write(2) in large blocks, flush/close explicitly (and in the destructor).
// Every write is checked: after the first failure (disk full, EIO, ...) the sink is failed(), discards
// what it is given, and the file is cut back to the last complete record (commit()), so it never ends
// in a partial line. records_written() counts the records that reached the file completely.
class FileSink {
 public:
  static constexpr std::size_t kBufferBytes = std::size_t{1} << 20;
  FileSink() = default;
  FileSink(const FileSink&) = delete;
  FileSink& operator=(const FileSink&) = delete;
  ~FileSink();
  // path "-" writes to stdout.
  [[nodiscard]] bool open(const std::string& path);
  // Checks, without creating or truncating anything, that open(path) would succeed: an existing file
  // is opened for writing and closed again; else its directory must be writable. "" on success.
  [[nodiscard]] static std::string check_writable(const std::string& path);
  [[nodiscard]] bool is_open() const { return fd_ >= 0; }
  // Space for at least n bytes at the end of the buffer (n <= kBufferBytes).
  [[nodiscard]] char* reserve(std::size_t n);
  // Ends one record (a frame) of n bytes written at reserve()'s pointer.
  void commit(std::size_t n) {
    used_ += n;
    rec_ends_[n_recs_++] = used_;
  }
  void append(const void* bytes, std::size_t n);  // not a record (headers, comments)
  bool flush();                                   // writes the buffer out; false on an I/O error (see error())
  bool close();                                   // flush + fsync-free close
  [[nodiscard]] bool failed() const { return failed_; }
  [[nodiscard]] std::uint64_t records_written() const { return records_written_; }
  [[nodiscard]] const std::string& error() const { return error_; }

 private:
  static constexpr std::size_t kMaxRecords = kBufferBytes / 16;     // more records per block: flushed early
  static constexpr std::size_t kAppendMark = std::size_t{1} << 63;  // rec_ends_ entry of an append()
  int fd_ = -1;
  bool owns_fd_ = false;
  bool failed_ = false;
  char* buf_ = nullptr;
  std::size_t used_ = 0;
  std::size_t* rec_ends_ = nullptr;  // end offsets in buf_ of the records since the last flush
  std::size_t n_recs_ = 0;
  std::uint64_t records_written_ = 0;
  std::uint64_t file_bytes_ = 0;  // bytes the file holds up to its last complete record or append
  std::string path_;
  std::string error_;
};

// candump -L writer.
class CandumpWriter {
 public:
  [[nodiscard]] bool open(const std::string& path) { return sink_.open(path); }
  void write(std::int64_t time_ns, std::string_view iface, const hal::CanFrame& frame) {
    char* p = sink_.reserve(kMaxLineChars);
    sink_.commit(format_candump_line(p, time_ns, iface, frame));
  }
  [[nodiscard]] bool failed() const { return sink_.failed(); }
  [[nodiscard]] std::uint64_t frames_written() const { return sink_.records_written(); }
  // Free-form comment line ("# ..."), ignored by every candump log reader.
  void comment(std::string_view text);
  bool flush() { return sink_.flush(); }
  bool close() { return sink_.close(); }
  [[nodiscard]] const std::string& error() const { return sink_.error(); }

 private:
  FileSink sink_;
};

// pcap writer, LINKTYPE_CAN_SOCKETCAN (227), nanosecond timestamps (magic 0xA1B23C4D).
// Record: can_id with EFF/RTR/ERR flags, big-endian; payload length; FD flags (0); 2 reserved;
// 8 data bytes (zero padded).
class PcapWriter {
 public:
  static constexpr std::uint32_t kLinkTypeCanSocketCan = 227;
  static constexpr std::uint32_t kMagicNanoseconds = 0xA1B23C4DU;
  static constexpr std::uint32_t kRecordBytes = 16;  // struct can_frame

  [[nodiscard]] bool open(const std::string& path);
  void write(std::int64_t time_ns, const hal::CanFrame& frame);
  [[nodiscard]] bool failed() const { return sink_.failed(); }
  [[nodiscard]] std::uint64_t frames_written() const { return sink_.records_written(); }
  bool flush() { return sink_.flush(); }
  bool close() { return sink_.close(); }
  [[nodiscard]] const std::string& error() const { return sink_.error(); }

 private:
  FileSink sink_;
};

// Streaming pcap reader (memory O(1): one record at a time through a buffered FILE): LINKTYPE_CAN_SOCKETCAN
// (227) with micro- or nanosecond timestamps in either byte order, classic CAN records (what PcapWriter,
// Wireshark and tcpdump write). Errors name the record: "FILE: record N (byte OFFSET): reason".
class PcapReader {
 public:
  PcapReader() = default;
  PcapReader(const PcapReader&) = delete;
  PcapReader& operator=(const PcapReader&) = delete;
  ~PcapReader();
  // Opens the file and checks its global header; false with error() set.
  [[nodiscard]] bool open(const std::string& path);
  // Next frame (time_ns from the record header); false at the end of the file or on an error.
  [[nodiscard]] bool next(hal::CanFrame& out, std::int64_t& time_ns);
  [[nodiscard]] bool failed() const { return !error_.empty(); }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] std::uint64_t frames_read() const { return records_; }
  // True when the first 4 bytes of the file are a pcap magic number (either precision, either order) or a
  // pcapng Section Header Block (tshark's and dumpcap's default format).
  [[nodiscard]] static bool looks_like_pcap(const std::string& path);
  // pcapng (else classic pcap).
  [[nodiscard]] bool is_pcapng() const { return pcapng_; }
  // Records whose CAN id was in host (little-endian) byte order: LINKTYPE_CAN_SOCKETCAN's id is big-endian,
  // but some writers used the host's order; a big-endian reading that SocketCAN cannot deliver (a standard
  // id with bits 11-28 set, an error frame with EFF or id bits) while the little-endian one is valid is read
  // swapped (what tshark's can.byte_swap preference does by hand).
  [[nodiscard]] std::uint64_t byte_swapped_ids() const { return byte_swapped_; }

 private:
  bool fail(const std::string& why);
  bool next_pcapng(hal::CanFrame& out, std::int64_t& time_ns);
  bool decode_record(const unsigned char* r, std::uint32_t caplen, std::uint32_t len, const std::string& where,
                     hal::CanFrame& out);
  std::FILE* f_ = nullptr;
  bool swap_ = false;
  bool nanos_ = false;
  bool pcapng_ = false;
  std::uint64_t byte_swapped_ = 0;
  // pcapng: per interface (IDB order) the link type and the timestamp unit in ns (if_tsresol).
  std::vector<std::pair<std::uint32_t, std::uint64_t>> ifaces_;
  std::uint64_t records_ = 0;
  std::uint64_t offset_ = 0;
  std::string path_;
  std::string error_;
};

}  // namespace wmr::tools::canlog
