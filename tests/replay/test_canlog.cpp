// Unit tests of tools/canlog: candump -L format/parse, error reporting, pcap records.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tools/canlog/canlog.hpp"

namespace canlog = wmr::tools::canlog;
using wmr::hal::CanFrame;

namespace {

std::string fmt(std::int64_t t_ns, const char* iface, const CanFrame& f) {
  char buf[canlog::kMaxLineChars];
  const std::size_t n = canlog::format_candump_line(buf, t_ns, iface, f);
  return std::string(buf, n);
}

CanFrame data_frame(std::uint32_t id, bool ext, std::vector<std::uint8_t> bytes) {
  CanFrame f{};
  f.id = id;
  f.extended = ext;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) f.data[i] = bytes[i];
  return f;
}

std::string temp_path(const char* name) { return std::string(::testing::TempDir()) + name; }

}  // namespace

// A standard data frame is written exactly like candump -L: 10-digit seconds, 6 digits, 3-digit id, uppercase.
TEST(CandumpFormat, StandardFrameExactText) {
  const CanFrame f = data_frame(0x1A, false, {0xde, 0xad, 0x0b});
  EXPECT_EQ(fmt(12'000'345'000, "can0", f), "(0000000012.000345) can0 01A#DEAD0B\n");
}

// Extended ids are 8 hex digits, DLC 0 gives nothing after '#'.
TEST(CandumpFormat, ExtendedAndEmpty) {
  EXPECT_EQ(fmt(1'700'000'000'123'456'789, "vcan0", data_frame(0x1ABCDEF, true, {})),
            "(1700000000.123456) vcan0 01ABCDEF#\n");
}

// Remote frames: "R" and a non-zero DLC after it, as lib.c prints them.
TEST(CandumpFormat, RemoteFrames) {
  CanFrame f{};
  f.id = 0x123;
  f.rtr = true;
  EXPECT_EQ(fmt(0, "can0", f), "(0000000000.000000) can0 123#R\n");
  f.dlc = 3;
  EXPECT_EQ(fmt(0, "can0", f), "(0000000000.000000) can0 123#R3\n");
  f.extended = true;
  f.id = 0x12345;
  EXPECT_EQ(fmt(0, "can0", f), "(0000000000.000000) can0 00012345#R3\n");
}

// Error frames carry CAN_ERR_FLAG in an 8-digit id.
TEST(CandumpFormat, ErrorFrameFlag) {
  CanFrame f = data_frame(0x04, false, {0, 0x08, 0, 0, 0, 0, 0, 0});
  f.error = true;
  EXPECT_EQ(fmt(1'000'000, "can0", f), "(0000000000.001000) can0 20000004#0008000000000000\n");
}

// Every frame kind survives format -> parse unchanged (random sweep).
TEST(CandumpParse, RoundTripRandom) {
  std::mt19937_64 rng(7);
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t r = rng();
    CanFrame f{};
    f.extended = (r & 1U) != 0U;
    f.id = static_cast<std::uint32_t>(r >> 8U) & (f.extended ? CanFrame::kExtIdMask : CanFrame::kStdIdMask);
    f.dlc = static_cast<std::uint8_t>((r >> 40U) % 9U);
    const unsigned kind = static_cast<unsigned>((r >> 44U) % 5U);
    if (kind == 0U) {
      f.rtr = true;
    } else if (kind == 1U) {
      f.error = true;
      f.extended = false;
      f.id &= CanFrame::kStdIdMask;  // error class bits (linux/can/error.h) fit in 11 bits
      f.dlc = 8;
    }
    if (!f.rtr) {
      const std::uint64_t d = rng();
      for (std::uint8_t b = 0; b < f.dlc; ++b) f.data[b] = static_cast<std::uint8_t>(d >> (8U * b));
    }
    const std::int64_t t_ns = static_cast<std::int64_t>(rng() % 4'000'000'000ULL) * 1000;
    const std::string line = fmt(t_ns, "can1", f);
    canlog::LogRecord rec;
    ASSERT_EQ(canlog::parse_candump_line(std::string_view(line).substr(0, line.size() - 1), rec),
              canlog::ParseError::kOk)
        << line;
    EXPECT_TRUE(same_content(rec.frame, f)) << line;
    EXPECT_EQ(rec.frame.extended, f.extended) << line;
    EXPECT_EQ(rec.time_ns, t_ns) << line;
    EXPECT_EQ(rec.iface, "can1");
  }
}

// Any fraction width that python-can's reader takes (float()): nanoseconds from the first nine digits,
// shorter ones padded, digits below 1 ns dropped; none, or more than 18, is an error.
TEST(CandumpParse, FractionWidths) {
  canlog::LogRecord rec;
  ASSERT_EQ(canlog::parse_candump_line("(1.123456789) can0 123#", rec), canlog::ParseError::kOk);
  EXPECT_EQ(rec.time_ns, 1'123'456'789);
  ASSERT_EQ(canlog::parse_candump_line("(1700000000.1234567891) can0 123#", rec), canlog::ParseError::kOk);
  EXPECT_EQ(rec.time_ns, 1'700'000'000'123'456'789);  // 10 digits, as python-can reads them
  ASSERT_EQ(canlog::parse_candump_line("(1.1234567) can0 123#", rec), canlog::ParseError::kOk);
  EXPECT_EQ(rec.time_ns, 1'123'456'700);
  ASSERT_EQ(canlog::parse_candump_line("(1.123) can0 123#", rec), canlog::ParseError::kOk);
  EXPECT_EQ(rec.time_ns, 1'123'000'000);
  EXPECT_EQ(canlog::parse_candump_line("(1.) can0 123#", rec), canlog::ParseError::kBadTimestamp);
  EXPECT_EQ(canlog::parse_candump_line("(1.1234567890123456789) can0 123#", rec), canlog::ParseError::kBadTimestamp);
}

// Data with '.' separators, lowercase hex, CR line ends and a trailing direction marker parse.
TEST(CandumpParse, TolerantForms) {
  canlog::LogRecord rec;
  ASSERT_EQ(canlog::parse_candump_line("(0000000001.000000) can0 123#11.22.aa\r", rec), canlog::ParseError::kOk);
  EXPECT_EQ(rec.frame.dlc, 3);
  EXPECT_EQ(rec.frame.data[2], 0xAA);
  EXPECT_EQ(canlog::parse_candump_line("(0000000001.000000) can0 123#1122 T", rec), canlog::ParseError::kOk);
}

// Each kind of malformed line gets its own error, never a crash.
TEST(CandumpParse, MalformedLines) {
  canlog::LogRecord rec;
  using E = canlog::ParseError;
  EXPECT_EQ(canlog::parse_candump_line("# comment", rec), E::kNotAFrame);
  EXPECT_EQ(canlog::parse_candump_line("", rec), E::kNotAFrame);
  EXPECT_EQ(canlog::parse_candump_line("(", rec), E::kBadTimestamp);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000 can0 123#", rec), E::kBadTimestamp);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000)", rec), E::kMissingIface);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0", rec), E::kBadId);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 12#00", rec), E::kBadId);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 800#00", rec), E::kBadId);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 C0000000#00", rec), E::kBadId);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 2ABCDEF0#B8", rec), E::kBadId);  // error class > 11 bits
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123", rec), E::kMissingHash);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123##0112", rec), E::kCanFdUnsupported);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123#1", rec), E::kBadData);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123#GG", rec), E::kBadData);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123#112233445566778899", rec), E::kDataTooLong);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123#R9", rec), E::kBadRtrDlc);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123#R12", rec), E::kBadRtrDlc);
  EXPECT_EQ(canlog::parse_candump_line("(1.000000) can0 123#00 junk", rec), E::kTrailingGarbage);
  EXPECT_EQ(canlog::parse_candump_line("(99999999999999999999.000000) can0 123#", rec), E::kBadTimestamp);
}

// The reader skips comments, stops at the first bad line and names its line number.
TEST(LogReader, ErrorCarriesLineNumber) {
  const std::string text =
      "# header\n"
      "(0000000001.000000) can0 123#01\n"
      "\n"
      "(0000000001.000100) can0 123#0\n"
      "(0000000001.000200) can0 123#02\n";
  canlog::LogReader r;
  r.open_buffer(text);
  canlog::LogRecord rec;
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.line, 2U);
  EXPECT_FALSE(r.next(rec));
  EXPECT_TRUE(r.failed());
  EXPECT_EQ(r.error_line(), 4U);
  EXPECT_NE(r.error_message().find(":4: bad data"), std::string::npos) << r.error_message();
}

// Lenient mode skips and counts malformed lines and keeps the good ones.
TEST(LogReader, LenientSkipsAndCounts) {
  const std::string text =
      "(0000000001.000000) can0 123#01\n"
      "(garbage\n"
      "(0000000001.000200) can0 123#02\n"
      "(0000000001.000300) can0 XYZ#02\n"
      "(0000000001.000400) can0 123#03";  // no final newline
  canlog::LogReader r;
  r.open_buffer(text, true);
  canlog::LogRecord rec;
  std::vector<std::uint8_t> seen;
  while (r.next(rec)) seen.push_back(rec.frame.data[0]);
  EXPECT_FALSE(r.failed());
  EXPECT_EQ(seen, (std::vector<std::uint8_t>{1, 2, 3}));
  EXPECT_EQ(r.skipped_lines(), 2U);
  EXPECT_EQ(r.first_skipped_line(), 2U);
}

// A written file is read back frame for frame through mmap; rewind starts again.
TEST(LogReader, FileRoundTripAndRewind) {
  const std::string path = temp_path("wmr_canlog_rt.log");
  canlog::CandumpWriter w;
  ASSERT_TRUE(w.open(path));
  w.comment("test");
  for (std::uint32_t k = 0; k < 5000; ++k)
    w.write(1'000'000'000LL + k * 1000LL, "can0", data_frame(k & 0x7FF, false, {static_cast<std::uint8_t>(k)}));
  ASSERT_TRUE(w.close());
  canlog::LogReader r;
  ASSERT_TRUE(r.open(path));
  for (int pass = 0; pass < 2; ++pass) {
    canlog::LogRecord rec;
    std::uint32_t k = 0;
    while (r.next(rec)) {
      ASSERT_EQ(rec.frame.id, k & 0x7FF);
      ASSERT_EQ(rec.frame.data[0], static_cast<std::uint8_t>(k));
      ASSERT_EQ(rec.time_ns, 1'000'000'000LL + k * 1000LL);
      ++k;
    }
    EXPECT_EQ(k, 5000U);
    EXPECT_EQ(r.ignored_lines(), 1U);
    r.rewind();
  }
  std::remove(path.c_str());
}

// A missing file is an I/O error with the path in the message.
TEST(LogReader, MissingFile) {
  canlog::LogReader r;
  EXPECT_FALSE(r.open("/nonexistent/dir/x.log"));
  EXPECT_NE(r.error_message().find("/nonexistent/dir/x.log"), std::string::npos);
}

// pcap: global header says link type 227; records carry the big-endian id with flags and padded data.
TEST(Pcap, HeaderAndRecordLayout) {
  const std::string path = temp_path("wmr_canlog.pcap");
  canlog::PcapWriter w;
  ASSERT_TRUE(w.open(path));
  CanFrame f = data_frame(0x1234567, true, {0xAA, 0xBB});
  w.write(5'000'000'123, f);
  ASSERT_TRUE(w.close());
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.size(), 24U + 16U + 16U);
  std::uint32_t magic = 0;
  std::uint32_t link = 0;
  std::memcpy(&magic, bytes.data(), 4);
  std::memcpy(&link, bytes.data() + 20, 4);
  EXPECT_EQ(magic, 0xA1B23C4DU);
  EXPECT_EQ(link, 227U);
  std::uint32_t sec = 0;
  std::uint32_t nsec = 0;
  std::memcpy(&sec, bytes.data() + 24, 4);
  std::memcpy(&nsec, bytes.data() + 28, 4);
  EXPECT_EQ(sec, 5U);
  EXPECT_EQ(nsec, 123U);
  const auto* rec = reinterpret_cast<const unsigned char*>(bytes.data() + 40);
  EXPECT_EQ(rec[0], 0x81);  // EFF flag | 0x01
  EXPECT_EQ(rec[1], 0x23);
  EXPECT_EQ(rec[2], 0x45);
  EXPECT_EQ(rec[3], 0x67);
  EXPECT_EQ(rec[4], 2);
  EXPECT_EQ(rec[8], 0xAA);
  EXPECT_EQ(rec[9], 0xBB);
  EXPECT_EQ(rec[10], 0);
  std::remove(path.c_str());
}
