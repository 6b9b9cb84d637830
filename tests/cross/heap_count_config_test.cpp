// Zero heap while loading a robot configuration (firmware/config with Debian's libinih.a): the static
// libinih.a references malloc/realloc/free (its heap line-buffer path, tests/control/check_no_heap_symbols.sh
// allows exactly those); firmware/config selects the stack buffer, so loading, printing and fingerprinting a
// configuration allocate nothing. The counter sees every kind of heap use (heap_count_test.cpp checks that).
#include <gtest/gtest.h>

#include <cstdio>

#include "firmware/config/robot_config.hpp"
#include "tests/support/alloc_counter.hpp"

namespace {

using namespace wmr::config;
using wmr::test_support::alloc_counts;

TEST(AllocCounter, LoadingAConfigurationAllocatesNothing) {
  static RobotConfig cfg;
  cfg = RobotConfig::paper(PaperScenario::kS1);
  // A good file (every key), a file with an error and a missing file: the parser's three ways out.
  std::FILE* devnull = std::fopen("/dev/null", "w");  // stdio's own buffer is allocated here, not below
  ASSERT_NE(devnull, nullptr);
  ASSERT_TRUE(print_config(cfg, devnull));
  const auto before = alloc_counts();
  const ConfigResult ok = load_robot_config(WMR_SOURCE_DIR "/configs/paper/s2.ini", cfg);
  const char bad[] = "[loop]\nrate_hz = 100\nrat_hz = 1\n";
  RobotConfig other;
  const ConfigResult err = load_robot_config_text(bad, sizeof bad - 1, "bad.ini", other);
  const ConfigResult missing = load_robot_config("/nonexistent.ini", other);
  const std::uint32_t crc = fingerprint(cfg);
  const bool printed = print_config(cfg, devnull);
  const auto after = alloc_counts();
  std::fclose(devnull);
  EXPECT_TRUE(ok.ok()) << ok.message;
  EXPECT_EQ(cfg.duration_s, 400.0);
  EXPECT_EQ(err.line, 3);
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(crc, 0U);
  EXPECT_TRUE(printed);
  EXPECT_EQ(after.allocations - before.allocations, 0U);
  EXPECT_EQ(after.bytes - before.bytes, 0U);
}

}  // namespace
