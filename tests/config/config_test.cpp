// The robot configuration (firmware/config/robot_config.hpp): the paper's files equal the built-in
// scenarios, every class of bad input is an error with its line, the printed configuration reads back with
// the same fingerprint, CRC-32 is the IEEE one.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "firmware/config/robot_config.hpp"
#include "firmware/runtime/scenario_config.hpp"

namespace {

using namespace wmr::config;

std::string src(const char* rel) { return std::string(WMR_SOURCE_DIR) + "/" + rel; }

std::string all_values(const RobotConfig& c) {
  std::string s;
  char buf[512];
  for (std::size_t i = 0; i < key_count(); ++i) {
    format_value(c, i, buf, sizeof buf);
    s += std::string(key_info(i).section) + "." + key_info(i).name + "=" + buf + "\n";
  }
  return s;
}

ConfigResult load_text(const std::string& text, RobotConfig& c) {
  return load_robot_config_text(text.data(), text.size(), "t.ini", c);
}

// The shipped files set every key, and to exactly the built-in scenario's value (all keys, hashed or not).
TEST(PaperFiles, EqualTheBuiltInScenarios) {
  for (const char* name : {"fig3", "s1", "s2"}) {
    PaperScenario s{};
    ASSERT_TRUE(parse_scenario(name, s));
    const RobotConfig builtin = RobotConfig::paper(s);
    // Start from a configuration that differs in every hashed key's neighbourhood: the file must set them all.
    RobotConfig c = RobotConfig::paper(s == PaperScenario::kFig3 ? PaperScenario::kS2 : PaperScenario::kFig3);
    const std::string path = src((std::string("configs/paper/") + name + ".ini").c_str());
    const ConfigResult r = load_robot_config(path.c_str(), c);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(all_values(c), all_values(builtin)) << name;
    EXPECT_EQ(fingerprint(c), fingerprint(builtin)) << name;
    for (std::size_t i = 0; i < key_count(); ++i) {
      if (key_info(i).type == KeyType::kText) continue;  // empty texts stay commented out
      EXPECT_EQ(c.source[i].kind, SourceKind::kFile) << name << " does not set " << key_info(i).name;
    }
  }
}

// RobotConfig::paper() gives the controller configuration of runtime/scenario_config.hpp, field for field.
TEST(PaperFiles, ControllerConfigEqualsTheRuntimeMapping) {
  for (const char* name : {"fig3", "s1", "s2"}) {
    PaperScenario s{};
    ASSERT_TRUE(parse_scenario(name, s));
    wmr::control::ControllerConfig a, b;
    ASSERT_TRUE(controller_config(RobotConfig::paper(s), a).ok());
    ASSERT_TRUE(wmr::runtime::scenario_controller_config(name, wmr::control::ControllerKind::kSofbc, 1.0, b));
    EXPECT_EQ(a.kind, b.kind);
    EXPECT_EQ(a.sofbc.k1, b.sofbc.k1);
    EXPECT_EQ(a.sofbc.k2, b.sofbc.k2);
    EXPECT_EQ(a.sofbc.lambda, b.sofbc.lambda);
    EXPECT_EQ(a.sofbc.kd, b.sofbc.kd);
    EXPECT_EQ(a.sofbc.eps_t, b.sofbc.eps_t) << name;
    EXPECT_EQ(a.sofbc.nu, b.sofbc.nu);
    EXPECT_EQ(a.sofbc.command_limit_V, b.sofbc.command_limit_V);
    EXPECT_EQ(a.sofbc.adaptive.gamma, b.sofbc.adaptive.gamma) << name;
    EXPECT_EQ(a.sofbc.adaptive.sigma, b.sofbc.adaptive.sigma);
    EXPECT_EQ(a.sofbc.adaptive.theta_hat_init, b.sofbc.adaptive.theta_hat_init);
    EXPECT_EQ(a.ofbc.k1, b.ofbc.k1);
    EXPECT_EQ(a.ofbc.adaptive.gamma, b.ofbc.adaptive.gamma);
    EXPECT_EQ(a.ofbc.eps_t, b.ofbc.eps_t);
    EXPECT_EQ(a.geometry.wheel_radius_m, b.geometry.wheel_radius_m);
    EXPECT_EQ(a.geometry.lookahead_m, b.geometry.lookahead_m);
    for (double t : {0.0, 1.3, 77.7}) {
      EXPECT_EQ(a.trajectory.sample(t).position_m, b.trajectory.sample(t).position_m);
      EXPECT_EQ(a.trajectory.sample(t).acceleration_mps2, b.trajectory.sample(t).acceleration_mps2);
    }
  }
}

struct BadCase {
  const char* text;
  ConfigError error;
  int line;
  const char* message_part;
};

// Every class of bad input: its error, its line and the words of its message.
TEST(BadConfig, EveryClassIsAnErrorWithItsLine) {
  const BadCase cases[] = {
      {"[loop]\nrate = 50\n", ConfigError::kUnknownKey, 2, "nearest valid key: [loop] rate_hz"},
      {"[robot]\nwheel_radius = 0.1\n", ConfigError::kUnknownKey, 2, "nearest valid key: [robot] wheel_radius_m"},
      {"[robot]\nrate_hz = 50\n", ConfigError::kUnknownKey, 2, "belongs in [loop]"},
      {"[loop]\nrate_hz = 50\n\nrate_hz = 100\n", ConfigError::kDuplicateKey, 4, "first on line 2"},
      {"[loop]\nrate_hz =\n", ConfigError::kMissingValue, 2, "missing value for rate_hz"},
      {"[loop]\nrate_hz = fast\n", ConfigError::kBadValue, 2, "is not a number"},
      {"[robot]\nwheel_radius_m = nan\n", ConfigError::kBadValue, 2, "not a finite number"},
      {"[robot]\nwheel_radius_m = 1e999\n", ConfigError::kBadValue, 2, "not a finite number"},
      {"[robot]\nwheel_radius_m = 0\n", ConfigError::kOutOfRange, 2, "out of range"},
      {"[robot]\nwheel_radius_m = -0.1\n", ConfigError::kOutOfRange, 2, "out of range"},
      {"[robot]\nlookahead_m = 0\n", ConfigError::kOutOfRange, 2, "lookahead_m"},
      {"[controller]\nsofbc_K1 = 50 -1\n", ConfigError::kOutOfRange, 2, "'-1' is out of range"},
      {"[controller]\nsofbc_K1 = 50\n", ConfigError::kBadValue, 2, "expected 2 numbers"},
      {"[controller]\nofbc_Gamma = 1 1 1 1 1\n", ConfigError::kBadValue, 2, "expected 4 numbers"},
      {"[loop]\nrate_hz = 10\n", ConfigError::kOutOfRange, 2, "[20, 500]"},
      {"[loop]\nrate_hz = 501\n", ConfigError::kOutOfRange, 2, "[20, 500]"},
      {"[loop]\nrate_hz = 50.5\n", ConfigError::kBadValue, 2, "whole number"},
      {"[controller]\nkind = pid\n", ConfigError::kBadValue, 2, "sofbc|ofbc"},
      {"# c\n[robots]\nwheel_radius_m = 0.1\n", ConfigError::kUnknownSection, 2, "unknown section [robots]"},
      {"[emptyunknown]\n", ConfigError::kUnknownSection, 1, "unknown section"},
      {"wheel_radius_m = 0.1\n", ConfigError::kSyntax, 1, "outside a section"},
      {"[robot]\nwheel_radius_m\n", ConfigError::kSyntax, 2, "expected 'key = value'"},
      {"[robot\n", ConfigError::kSyntax, 1, "expected"},
      {"[bus]\nright_node_id = 5\n", ConfigError::kInconsistent, 2, "fixed ids"},
      {"[trajectory]\nkind = waypoints\n", ConfigError::kInconsistent, 2, "waypoint_file"},
  };
  for (const BadCase& bc : cases) {
    RobotConfig c = RobotConfig::paper(PaperScenario::kS1);
    const ConfigResult r = load_text(bc.text, c);
    EXPECT_EQ(r.error, bc.error) << bc.text << " -> " << r.message;
    EXPECT_EQ(r.line, bc.line) << bc.text << " -> " << r.message;
    EXPECT_NE(std::strstr(r.message, bc.message_part), nullptr) << bc.text << " -> " << r.message;
    EXPECT_EQ(std::strncmp(r.message, "t.ini:", 6), 0) << r.message;
    EXPECT_EQ(std::strchr(r.message, '\n'), nullptr) << "one line: " << r.message;
  }
}

TEST(BadConfig, LongLinesNulBytesAndUnreadableFiles) {
  RobotConfig c;
  std::string long_line = "[robot]\n# " + std::string(400, 'x') + "\n";
  ConfigResult r = load_text(long_line, c);
  EXPECT_EQ(r.error, ConfigError::kSyntax) << r.message;
  EXPECT_EQ(r.line, 2);
  // inih's line buffer (ini_max_line = 200): 198 characters and the line end fit, 199 do not.
  EXPECT_TRUE(load_text("[robot]\n#" + std::string(197, 'x') + "\n", c).ok());
  r = load_text("[robot]\n#" + std::string(198, 'x') + "\n", c);
  EXPECT_EQ(r.error, ConfigError::kSyntax);
  EXPECT_NE(std::strstr(r.message, "line longer than 198 characters"), nullptr) << r.message;
  const std::string nul("[robot]\n\0x = 1\n", 14);
  r = load_text(nul, c);
  EXPECT_EQ(r.error, ConfigError::kUnreadable) << r.message;
  r = load_robot_config("/nonexistent/robot.ini", c);
  EXPECT_EQ(r.error, ConfigError::kUnreadable);
  EXPECT_STREQ(r.message, "/nonexistent/robot.ini:0: cannot read: No such file or directory");
  r = load_robot_config(WMR_SOURCE_DIR, c);  // a directory
  EXPECT_EQ(r.error, ConfigError::kUnreadable) << r.message;
  std::string big(kMaxConfigBytes + 1, '#');
  r = load_text(big, c);
  EXPECT_EQ(r.error, ConfigError::kUnreadable) << r.message;
}

// The file loader streams the file to inih through a small chunk (kConfigReadChunkBytes): through the
// file it gives exactly what the in-memory loader gives for the same text (values, sources with their
// lines, error, line and message), also when lines cross chunk boundaries and for every bad input above.
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = std::string(::testing::TempDir()) + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  EXPECT_NE(f, nullptr);
  if (f != nullptr) {
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  return path;
}

std::string read_all(const std::string& path) {
  std::string text;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  EXPECT_NE(f, nullptr) << path;
  if (f == nullptr) return text;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  std::fclose(f);
  return text;
}

void expect_same_load(const std::string& text, const std::string& file_name) {
  const std::string path = write_temp(file_name, text);
  RobotConfig a = RobotConfig::paper(PaperScenario::kFig3), b = a;
  const ConfigResult ra = load_robot_config(path.c_str(), a);
  const ConfigResult rb = load_robot_config_text(text.data(), text.size(), path.c_str(), b);
  EXPECT_EQ(ra.error, rb.error) << file_name << ": " << ra.message << " | " << rb.message;
  EXPECT_EQ(ra.line, rb.line) << file_name;
  EXPECT_STREQ(ra.message, rb.message) << file_name;
  EXPECT_EQ(all_values(a), all_values(b)) << file_name;
  for (std::size_t i = 0; i < key_count(); ++i) {
    EXPECT_EQ(a.source[i].kind, b.source[i].kind) << file_name << " " << key_info(i).name;
    EXPECT_EQ(a.source[i].line, b.source[i].line) << file_name << " " << key_info(i).name;
  }
}

TEST(Config, StreamedFileEqualsTheInMemoryText) {
  static_assert(kConfigReadChunkBytes < 1024, "the files below must span several chunks");
  for (const char* name : {"fig3", "s1", "s2"}) {
    const std::string text = read_all(src((std::string("configs/paper/") + name + ".ini").c_str()));
    ASSERT_GT(text.size(), 3 * kConfigReadChunkBytes) << name;
    expect_same_load(text, std::string(name) + ".ini");
    // An error far into the file (many chunks in): the same line as in memory.
    expect_same_load(text + "\n[loop]\nrat_hz = 5\n", std::string(name) + "_tail_error.ini");
  }
  expect_same_load(read_all(src("configs/examples/small_indoor.ini")), "small_indoor.ini");
  // Lines of every length up to inih's limit around the chunk boundaries, then one too long.
  std::string text = "[loop]\n";
  for (std::size_t len = 1; len <= 198; len += 7) {
    text.append(1, '#').append(len - 1, 'x').append(1, '\n');
  }
  text += "rate_hz = 100\n";
  expect_same_load(text, "long_lines.ini");
  expect_same_load(std::string(text).append(1, '#').append(260, 'y').append(1, '\n'), "too_long.ini");
  // No final newline; an empty file; a NUL byte past the first chunk (in memory refused up front, streamed
  // when reached: the same error, line 0, and the same message).
  expect_same_load("[loop]\nrate_hz = 200", "no_newline.ini");
  expect_same_load("", "empty.ini");
  std::string nul;
  for (int i = 0; i < 20; ++i) nul += "# a comment line of forty characters..\n";
  nul.append("[loop]\n").append(1, '\0').append("rate_hz = 1\n");
  ASSERT_GT(nul.find('\0'), kConfigReadChunkBytes);
  expect_same_load(nul, "nul.ini");
  // Every bad-file fixture of the command-line tests.
  for (const char* bad : {"bad_word",    "duplicate_key",   "infinite",        "lookahead_zero", "missing_value",
                          "native_ids",  "negative_gain",   "negative_sigma",  "no_equals",      "non_finite",
                          "non_numeric", "outside_section", "radius_zero",     "rate_fraction",  "rate_high",
                          "rate_low",    "unknown_key",     "unknown_section", "vector_count",   "wrong_section"}) {
    const std::string t = read_all(src((std::string("tests/config/bad/") + bad + ".ini").c_str()));
    expect_same_load(t, std::string(bad) + ".ini");
  }
  // A file over the limit: refused as a whole before parsing (line 0), like the text.
  expect_same_load(std::string(kMaxConfigBytes + 1, '#'), "big.ini");
}

// Comments (# and ;, whole-line and inline), white space, sections in any order, [plant] ignored.
TEST(Config, AcceptsCommentsAndIgnoresThePlantSection) {
  RobotConfig c = RobotConfig::paper(PaperScenario::kS1);
  const ConfigResult r = load_text(
      "; comment\n# comment\n[plant]\nmc_kg = 12\nnonsense = 1\n[loop]\n  rate_hz = 200   # inline\n"
      "[robot]\nwheel_radius_m=0.05 ; inline\n[controller]\nsofbc_K1 = 10, 20\n",
      c);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(c.rate_hz, 200);
  EXPECT_EQ(c.period_s(), 1.0 / 200.0);
  EXPECT_EQ(c.period_ns(), 5'000'000);
  EXPECT_EQ(c.geometry.wheel_radius_m, 0.05);
  EXPECT_EQ(c.sofbc.k1(0), 10.0);
  EXPECT_EQ(c.sofbc.k1(1), 20.0);
  EXPECT_EQ(c.source[find_key("rate_hz")].kind, SourceKind::kFile);
  EXPECT_EQ(c.source[find_key("rate_hz")].line, 7);
  EXPECT_EQ(c.source[find_key("lookahead_m")].kind, SourceKind::kDefault);
}

// The extension takes the sections it owns, with the line; its message becomes the error.
TEST(Config, ExtensionGetsItsSections) {
  struct Ctx {
    int calls = 0;
    int last_line = 0;
  } ctx;
  ConfigExtension ext;
  ext.ctx = &ctx;
  ext.owns_section = [](void*, const char* s) {
    return std::strcmp(s, "plant") == 0 || std::strcmp(s, "campaign") == 0;
  };
  ext.apply = [](void* p, const char*, const char* key, const char*, int line) -> const char* {
    auto* x = static_cast<Ctx*>(p);
    ++x->calls;
    x->last_line = line;
    return std::strcmp(key, "bad") == 0 ? "unknown key 'bad' in [plant]" : nullptr;
  };
  RobotConfig c;
  std::string t = "[plant]\nmc_kg = 1\n[campaign]\nruns = 3\n";
  ConfigResult r = load_robot_config_text(t.data(), t.size(), "e.ini", c, &ext);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(ctx.calls, 2);
  EXPECT_EQ(ctx.last_line, 4);
  t = "[plant]\n\nbad = 1\n";
  r = load_robot_config_text(t.data(), t.size(), "e.ini", c, &ext);
  EXPECT_EQ(r.line, 3);
  EXPECT_STREQ(r.message, "e.ini:3: unknown key 'bad' in [plant]");
  // Without an extension [campaign] is unknown to the firmware.
  t = "[campaign]\nruns = 3\n";
  r = load_text(t, c);
  EXPECT_EQ(r.error, ConfigError::kUnknownSection);
}

// --print-config's output is a valid configuration file that reads back to the same values and fingerprint.
TEST(Config, PrintedConfigReadsBackWithTheSameFingerprint) {
  RobotConfig c = RobotConfig::paper(PaperScenario::kFig3);
  const std::string t =
      "[loop]\nrate_hz = 100\n[controller]\nkind = ofbc\nsofbc_K1 = 0.1 0.30000000000000004\n"
      "[trajectory]\nkind = circle\ncircle_radius_m = 1.2345678901234567\n";
  ASSERT_TRUE(load_text(t, c).ok());
  ASSERT_TRUE(set_from_flag(c, "sofbc_nu", "0.1").ok());
  EXPECT_EQ(c.source[find_key("sofbc_nu")].kind, SourceKind::kFlag);
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  ASSERT_TRUE(print_config(c, f));
  std::rewind(f);
  std::string printed;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) printed.append(buf, n);
  std::fclose(f);
  EXPECT_NE(printed.find("rate_hz = 100   # Hz [20, 500], file:2"), std::string::npos) << printed;
  EXPECT_NE(printed.find("sofbc_nu = 0.1   #"), std::string::npos);
  EXPECT_NE(printed.find(", flag"), std::string::npos);
  EXPECT_NE(printed.find(", default"), std::string::npos);
  RobotConfig back = RobotConfig::paper(PaperScenario::kS2);
  const ConfigResult r = load_robot_config_text(printed.data(), printed.size(), "printed.ini", back);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(fingerprint(back), fingerprint(c));
  EXPECT_EQ(all_values(back), all_values(c));
  EXPECT_NE(fingerprint(c), fingerprint(RobotConfig::paper(PaperScenario::kFig3)));
}

// CRC-32 (IEEE 802.3) check value, and the fingerprint of the canonical text.
TEST(Config, FingerprintIsCrc32OfTheCanonicalText) {
  EXPECT_EQ(crc32_ieee("123456789", 9), 0xCBF43926U);
  const RobotConfig c = RobotConfig::paper(PaperScenario::kS1);
  char text[16384];
  const std::size_t n = canonical_text(c, text, sizeof text);
  ASSERT_GT(n, 0U);
  EXPECT_EQ(fingerprint(c), crc32_ieee(text, n));
  EXPECT_NE(std::strstr(text, "loop.rate_hz=50\n"), nullptr);
  EXPECT_EQ(std::strstr(text, "loop.duration_s="), nullptr);  // how a run is started is not hashed
  RobotConfig d = c;
  d.duration_s = 3.0;
  std::snprintf(d.bus_interface, sizeof d.bus_interface, "udp:239.0.0.1");
  EXPECT_EQ(fingerprint(d), fingerprint(c));
  d.geometry.lookahead_m = 0.2;
  EXPECT_NE(fingerprint(d), fingerprint(c));
}

}  // namespace
