// Logs survive a crash (issue 10): the emulator's plant log is on disk while it runs (every second of
// emulator time, at every fault transition, never a cut row: issue 14 buffers it as the firmware's log), and
// wmr-hil-log's CSV reader accepts a log whose last line was cut (and says which).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "sim/node/emulator_node.hpp"
#include "sim/node/hil_log.hpp"

namespace {

using wmr::sim::node::EmulatorRow;

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::vector<EmulatorRow> rows(int n) {
  std::vector<EmulatorRow> out;
  for (int k = 0; k < n; ++k) {
    EmulatorRow r;
    r.k = static_cast<std::uint64_t>(k);
    r.t_s = 0.02 * k;
    r.q = wmr::sim::Vec3{1.0 + k, 2.0, 0.5};
    r.status_bits_l = k == 2 ? 1 : 0;  // a fault transition
    out.push_back(r);
  }
  return out;
}

std::size_t lines(const std::string& text) {
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

// The plant log is buffered like the firmware's: what a SIGKILL leaves (the file as another handle sees it)
// always ends at a line boundary, lags the rows written by at most kFlushEvery_s of emulator time, holds
// every fault transition at once, and the streamed file equals the one written at the end.
TEST(CrashLogs, PlantLogIsOnDiskEverySecondAndNeverCut) {
  using wmr::sim::node::PlantCsvStream;
  const std::string streamed = ::testing::TempDir() + "wmr_crash_streamed.csv";
  const std::string at_end = ::testing::TempDir() + "wmr_crash_at_end.csv";
  constexpr int kRows = 200;  // 4 s at 50 Hz
  std::vector<EmulatorRow> rs = rows(kRows);
  rs[130].status_bits_r = 4;  // a fault transition at t = 2.6 s (and back at 2.62 s)
  PlantCsvStream s;
  ASSERT_TRUE(s.open(streamed));
  EXPECT_EQ(lines(slurp(streamed)), 1U);  // the header at once
  for (int i = 0; i < kRows; ++i) {
    ASSERT_TRUE(s.write(rs[static_cast<std::size_t>(i)]));
    const std::string text = slurp(streamed);
    ASSERT_FALSE(text.empty());
    ASSERT_EQ(text.back(), '\n') << "after row " << i;  // never a cut row
    const std::size_t on_disk = lines(text) - 1;
    // Rows older than a second of emulator time (k + 50 <= i at 0.02 s per row) are on disk.
    constexpr std::size_t kRowsPerSecond = 50;
    EXPECT_GE(on_disk + kRowsPerSecond, static_cast<std::size_t>(i) + 1) << "after row " << i;
    EXPECT_LT(on_disk, static_cast<std::size_t>(i) + 2);
    if (i == 2 || i == 3 || i == 130 || i == 131) {
      EXPECT_EQ(on_disk, static_cast<std::size_t>(i) + 1) << "transition " << i;
    }
  }
  EXPECT_LT(s.flushes(), 12U);  // about one write(2) per second, plus the four transitions
  EXPECT_GT(s.flushes(), 3U);
  ASSERT_TRUE(s.flush());
  EXPECT_EQ(lines(slurp(streamed)), static_cast<std::size_t>(kRows) + 1);
  ASSERT_TRUE(s.close());
  ASSERT_TRUE(wmr::sim::node::write_plant_csv(at_end, rs));
  EXPECT_EQ(slurp(streamed), slurp(at_end));
  std::remove(streamed.c_str());
  std::remove(at_end.c_str());
}

// At a loop rate whose second of rows does not fit the buffer (10 kHz, ~160 long rows per 64 KiB), the
// buffer is flushed before it fills: the file still only ever ends at a row boundary, and it never lags by
// a buffer's worth of bytes.
TEST(CrashLogs, PlantLogFlushesBeforeTheBufferFills) {
  using wmr::sim::node::PlantCsvStream;
  const std::string path = ::testing::TempDir() + "wmr_crash_full.csv";
  constexpr int kRows = 600;  // 0.06 s of emulator time: no flush by time
  PlantCsvStream s;
  ASSERT_TRUE(s.open(path));
  std::vector<std::size_t> disk_bytes;
  for (int k = 0; k < kRows; ++k) {
    EmulatorRow r;
    r.k = static_cast<std::uint64_t>(k);
    r.t_s = 1e-4 * k;
    r.q = wmr::sim::Vec3{-1.2345678901234567e-300 * (k + 1), 2.2250738585072014e-308, -0.1234567890123456789};
    r.v = wmr::sim::Vec2{-9.8765432109876543e+299, 1.0 / 3.0};
    r.y_true_m = r.yd_m = r.e_m = r.u_cmd_V = r.u_as_V = r.v;
    ASSERT_TRUE(s.write(r));
    const std::string text = slurp(path);
    ASSERT_EQ(text.back(), '\n') << "after row " << k;
    disk_bytes.push_back(text.size());
  }
  ASSERT_TRUE(s.close());
  const std::string all = slurp(path);
  EXPECT_EQ(lines(all), static_cast<std::size_t>(kRows) + 1);
  // Bytes written up to and including row k (the header and k + 1 rows), against what was on disk then.
  std::size_t end = all.find('\n') + 1;
  std::size_t max_lag = 0;
  for (int k = 0; k < kRows; ++k) {
    end = all.find('\n', end) + 1;
    max_lag = std::max(max_lag, end - disk_bytes[static_cast<std::size_t>(k)]);
  }
  EXPECT_GE(s.flushes(), all.size() / PlantCsvStream::kBufferBytes);  // the buffer decided, not the clock
  EXPECT_GE(s.flushes(), 2U);
  EXPECT_LE(max_lag + PlantCsvStream::kMaxLineBytes, PlantCsvStream::kBufferBytes);
  EXPECT_GT(max_lag, PlantCsvStream::kBufferBytes / 2);  // and it did buffer
  std::remove(path.c_str());
}

// A cut last line is dropped and reported; the rows before it are kept; a cut number inside a finished
// line is still an error.
TEST(CrashLogs, HilLogReaderAcceptsACutLastLine) {
  const std::string path = ::testing::TempDir() + "wmr_crash_cut.csv";
  ASSERT_TRUE(wmr::sim::node::write_plant_csv(path, rows(3)));
  std::string text = slurp(path);
  text.resize(text.size() - 20);  // the writer died inside the last row
  { std::ofstream(path, std::ios::binary) << text; }
  wmr::sim::node::CsvTable t;
  ASSERT_EQ(wmr::sim::node::read_csv(path, t), "");
  EXPECT_EQ(t.rows.size(), 2U);
  EXPECT_EQ(t.cut_line, 4U);
  { std::ofstream(path, std::ios::binary) << "k,t_s\n0,0.0\n1,0.0x2\n"; }
  EXPECT_NE(wmr::sim::node::read_csv(path, t).find("line 3: not a number"), std::string::npos);
  { std::ofstream(path, std::ios::binary) << "k,t_s\n0,0\n1,0.02\n"; }
  ASSERT_EQ(wmr::sim::node::read_csv(path, t), "");
  EXPECT_EQ(t.rows.size(), 2U);
  EXPECT_EQ(t.cut_line, 0U);
  std::remove(path.c_str());
}

}  // namespace
