// The command-line layer (firmware/config/options.hpp) on its own: parsing into program options and key
// arguments, the order of key flags and --set, a flag overriding only its key, hex ids, the error kinds.
#include "firmware/config/options.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

namespace {

using wmr::cli::KeyArgs;
using wmr::cli::Option;
using wmr::cli::Status;
namespace config = wmr::config;

struct Outcome {
  Status status = Status::kOk;
  std::string err;  // what parse()/apply() printed on stderr
};

// argv from words; stderr captured through a temporary file.
template <typename Fn>
Outcome with_stderr(Fn&& fn) {
  Outcome r;
  std::fflush(stderr);
  std::FILE* tmp = std::tmpfile();
  const int saved = dup(fileno(stderr));
  dup2(fileno(tmp), fileno(stderr));
  r.status = fn();
  std::fflush(stderr);
  dup2(saved, fileno(stderr));
  close(saved);
  std::rewind(tmp);
  char buf[1024];
  while (std::fgets(buf, sizeof buf, tmp) != nullptr) r.err += buf;
  std::fclose(tmp);
  return r;
}

struct Prog {
  double tf = -1.0;
  long long cycles = -1;
  const char* log = nullptr;
  bool quiet = false;
  KeyArgs keys;
  std::vector<std::string> words;
  std::vector<char*> argv;

  Outcome parse(std::vector<std::string> w) {
    words = std::move(w);
    words.insert(words.begin(), "prog");
    argv.clear();
    for (std::string& s : words) argv.push_back(s.data());
    const Option opts[] = {
        Option::real("--tf", "S", 0.02, 1e7, &tf, "run length"),
        Option::integer("--cycles", "N", 1, 1000, &cycles, "cycles"),
        Option::text("--log", "FILE", &log, "log"),
        Option::flag("--quiet", &quiet, "quiet"),
        Option::key_alias("--seed", "N", "seed", "a host key"),
    };
    return with_stderr([&] { return wmr::cli::parse("prog", static_cast<int>(argv.size()), argv.data(), opts, keys); });
  }
};

int lines(const std::string& s) {
  int n = 0;
  for (const char c : s) n += c == '\n' ? 1 : 0;
  return n;
}

TEST(Options, ProgramOptionsAndKeyArgumentsInOrder) {
  Prog p;
  const Outcome r = p.parse({"--tf", "2.5", "--nu", "0.5", "--quiet", "--set", "drivers.vesc_right_id=0x0A", "--seed",
                             "7", "--log", "x.csv", "--driver-profile", "vesc"});
  ASSERT_EQ(r.status, Status::kOk) << r.err;
  EXPECT_EQ(p.tf, 2.5);
  EXPECT_TRUE(p.quiet);
  EXPECT_STREQ(p.log, "x.csv");
  ASSERT_EQ(p.keys.count, 4U);
  char key[64];
  ASSERT_TRUE(wmr::cli::key_text(p.keys.arg[0], key, sizeof key));
  EXPECT_STREQ(key, "controller.sofbc_nu");
  ASSERT_TRUE(wmr::cli::key_text(p.keys.arg[1], key, sizeof key));
  EXPECT_STREQ(key, "drivers.vesc_right_id");
  EXPECT_STREQ(p.keys.arg[1].value, "0x0A");
  ASSERT_TRUE(wmr::cli::key_text(p.keys.arg[2], key, sizeof key));
  EXPECT_STREQ(key, "seed");
  ASSERT_TRUE(wmr::cli::key_text(p.keys.arg[3], key, sizeof key));
  EXPECT_STREQ(key, "drivers.profile");
}

TEST(Options, AFlagOverridesOnlyItsKey) {
  config::RobotConfig cfg = config::RobotConfig::paper(config::PaperScenario::kS1);
  const char ini[] = "[drivers]\nvesc_right_id = 10\nvesc_left_id = 11\nvesc_min_input_V = 18\n";
  ASSERT_TRUE(config::load_robot_config_text(ini, sizeof ini - 1, "t.ini", cfg).ok());
  Prog p;
  ASSERT_EQ(p.parse({"--driver-profile", "vesc", "--vesc-left-id", "0x0c"}).status, Status::kOk);
  const Outcome r = with_stderr([&] { return wmr::cli::apply("prog", p.keys, cfg) ? Status::kOk : Status::kUsage; });
  ASSERT_EQ(r.status, Status::kOk) << r.err;
  EXPECT_EQ(cfg.driver_profile, config::DriverProfileKind::kVesc);
  EXPECT_EQ(cfg.vesc_right_id, 10);  // the file's
  EXPECT_EQ(cfg.vesc_left_id, 12);   // the flag's, in hex
  EXPECT_EQ(cfg.vesc_min_input_V, 18.0);
  EXPECT_EQ(cfg.source[config::find_key("drivers.vesc_right_id")].kind, config::SourceKind::kFile);
  EXPECT_EQ(cfg.source[config::find_key("drivers.vesc_left_id")].kind, config::SourceKind::kFlag);
}

TEST(Options, TheProfileFlagMovesUnsetNodeIdsToItsDefaults) {
  config::RobotConfig cfg = config::RobotConfig::paper(config::PaperScenario::kS1);
  Prog p;
  ASSERT_EQ(p.parse({"--driver-profile", "cia402", "--left-node-id", "9"}).status, Status::kOk);
  ASSERT_EQ(with_stderr([&] { return wmr::cli::apply("prog", p.keys, cfg) ? Status::kOk : Status::kUsage; }).status,
            Status::kOk);
  EXPECT_EQ(cfg.right_node_id, config::kCia402RightNode);
  EXPECT_EQ(cfg.left_node_id, 9);
}

TEST(Options, OneLinePerErrorKind) {
  struct Case {
    std::vector<std::string> args;
    std::string text;
  };
  const std::vector<Case> parse_errors = {
      {{"--tf"}, "prog: --tf: value is missing"},
      {{"--nu"}, "prog: --nu: value is missing"},
      {{"--tf", "abc"}, "prog: --tf: 'abc' is not a number (expected a number in [0.02, 10000000])"},
      {{"--cycles", "1001"}, "prog: --cycles: '1001' is out of range"},
      {{"--nuu", "1"}, "prog: unknown option '--nuu' (nearest: --nu; see --help)"},
      {{"--quiett"}, "(nearest: --quiet;"},
      {{"--set", "novalue"}, "prog: --set: 'novalue' is not KEY=VALUE"},
  };
  for (const Case& c : parse_errors) {
    Prog p;
    const Outcome r = p.parse(c.args);
    EXPECT_EQ(r.status, Status::kUsage) << c.args[0];
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.text), std::string::npos) << r.err;
  }
  const std::vector<Case> apply_errors = {
      {{"--nu", "0"},
       "prog: --nu (controller.sofbc_nu): sofbc_nu: '0' is out of range (expected a number in [1e-06, 1000000]"},
      {{"--vesc-min-input-V", "101"}, "[0, 100] V"},
      {{"--vesc-right-id", "0x100"}, "[0, 254]"},
      {{"--vesc-right-id", "0x"}, "is not a number"},
      {{"--nu", " 1"}, "white space"},
      {{"--nu", ""}, "the value is empty (expected a number in [1e-06, 1000000])"},
      {{"--driver-profile", "can"}, "is not one of native|vesc|cia402"},
      {{"--set", "drivers.vesc_min_inputV=1"},
       "unknown key 'drivers.vesc_min_inputV' (nearest: drivers.vesc_min_input_V"},
      {{"--right-node-id", "7"}, "native uses the DBC's fixed ids"},
  };
  for (const Case& c : apply_errors) {
    Prog p;
    ASSERT_EQ(p.parse(c.args).status, Status::kOk) << c.args[0];
    config::RobotConfig cfg = config::RobotConfig::paper(config::PaperScenario::kS1);
    const Outcome r = with_stderr([&] { return wmr::cli::apply("prog", p.keys, cfg) ? Status::kOk : Status::kUsage; });
    EXPECT_EQ(r.status, Status::kUsage) << c.args[0];
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.text), std::string::npos) << r.err;
  }
}

TEST(Options, TooManyKeyArgumentsIsAUsageError) {
  std::vector<std::string> args;
  for (std::size_t i = 0; i <= wmr::cli::kMaxKeyArgs; ++i) {
    args.push_back("--nu");
    args.push_back("1");
  }
  Prog p;
  const Outcome r = p.parse(args);
  EXPECT_EQ(r.status, Status::kUsage);
  EXPECT_EQ(lines(r.err), 1) << r.err;
}

TEST(Options, HelpIsReportedNotPrinted) {
  Prog p;
  const Outcome r = p.parse({"--tf", "1", "-h"});
  EXPECT_EQ(r.status, Status::kHelp);
  EXPECT_TRUE(r.err.empty());
}

// Every flag names a key and is found by its name; flag_key() and find_flag() agree.
TEST(Options, TheFlagTableNamesKeys) {
  ASSERT_GT(config::flag_count(), 0U);
  for (std::size_t i = 0; i < config::flag_count(); ++i) {
    EXPECT_GE(config::flag_key(i), 0) << config::flag_name(i);
    EXPECT_EQ(config::find_flag(config::flag_name(i)), static_cast<int>(i));
  }
  EXPECT_EQ(config::find_flag("--vesc-ids"), -1);  // the pair flags are gone: one flag, one key
  EXPECT_EQ(config::find_flag("--cia402-nodes"), -1);
}

}  // namespace
