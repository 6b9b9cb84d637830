// The command-line layer of every program: one table of options per program, the robot configuration's
// flags (each an alias of one key of the key table, robot_config.hpp flag_count()) and --set KEY=VALUE,
// one usage printer, one message per kind of error. Robot code (wmr-firmware's main runs on the robot):
// no heap, fixed tables, plain pointers; host programs use it as it is.
//
//   const char* log_path = nullptr;  double tf_s = -1.0;  bool quiet = false;
//   const cli::Option opts[] = {
//       cli::Option::text("--log", "FILE", &log_path, "per-cycle CSV log"),
//       cli::Option::real("--tf", "SECONDS", 0.02, 1e7, &tf_s, "run length"),
//       cli::Option::flag("--quiet", &quiet, "no summary"),
//   };
//   cli::KeyArgs keys;  // the key flags and --set, in command-line order
//   switch (cli::parse("wmr-firmware", argc, argv, opts, keys)) { ... kHelp: usage, kUsage: return 2 }
//   ... load the file into rc ...
//   if (!cli::apply("wmr-firmware", keys, rc)) return 2;  // the flags over the file
//
// Parsing: a program option stores its value at once (numbers strictly, in the option's range); a key flag
// (--nu X, --driver-profile vesc) and --set section.key=VALUE are kept and applied later by apply(), after
// the configuration file, with the key's own parsing and range (the same as in the file): a flag
// overrides its key and nothing else. One line on stderr per error, and the caller exits 2:
//   PROG: --opt: value is missing
//   PROG: --opt: 'x' is not a number (expected a number in [LO, HI])        (and the out-of-range form)
//   PROG: unknown option '--nuu' (nearest: --nu; see --help)
//   PROG: --nu (controller.sofbc_nu): '0' is out of range (expected a number in [1e-06, 1e+06] )
//   PROG: --set: unknown key 'sofbc_nuu' (nearest: controller.sofbc_nu)
#pragma once

#include <cstddef>
#include <cstdio>

#include "firmware/config/robot_config.hpp"

namespace wmr::cli {

enum class Status : unsigned char { kOk = 0, kHelp, kUsage };
enum class Kind : unsigned char { kFlag, kText, kReal, kInt, kCall, kKeyAlias };

// A program option (not a robot key). kKeyAlias: an alias of a key outside the robot key table (a host
// program's [plant] key: --seed = --set seed=N), kept in KeyArgs in command-line order like --set. kCall: call(ctx, prog, name, value) takes the value (nullptr for an
// option without a metavar); it prints its one line and returns false on a bad value.
using CallFn = bool (*)(void* ctx, const char* prog, const char* option, const char* value);
struct Option {
  const char* name = "";
  Kind kind = Kind::kFlag;
  const char* metavar = nullptr;  // nullptr: takes no value
  const char* help = "";
  double min = 0.0;
  double max = 0.0;
  bool* flag_out = nullptr;
  const char** text_out = nullptr;
  double* real_out = nullptr;
  long long* int_out = nullptr;
  CallFn call = nullptr;
  void* ctx = nullptr;
  const char* key = nullptr;  // kKeyAlias

  static constexpr Option flag(const char* name, bool* out, const char* help) {
    Option o;
    o.name = name;
    o.kind = Kind::kFlag;
    o.help = help;
    o.flag_out = out;
    return o;
  }
  static constexpr Option text(const char* name, const char* metavar, const char** out, const char* help) {
    Option o;
    o.name = name;
    o.kind = Kind::kText;
    o.metavar = metavar;
    o.help = help;
    o.text_out = out;
    return o;
  }
  static constexpr Option real(const char* name, const char* metavar, double lo, double hi, double* out,
                               const char* help) {
    Option o;
    o.name = name;
    o.kind = Kind::kReal;
    o.metavar = metavar;
    o.help = help;
    o.min = lo;
    o.max = hi;
    o.real_out = out;
    return o;
  }
  static constexpr Option integer(const char* name, const char* metavar, long long lo, long long hi, long long* out,
                                  const char* help) {
    Option o;
    o.name = name;
    o.kind = Kind::kInt;
    o.metavar = metavar;
    o.help = help;
    o.min = static_cast<double>(lo);
    o.max = static_cast<double>(hi);
    o.int_out = out;
    return o;
  }
  static constexpr Option key_alias(const char* name, const char* metavar, const char* key, const char* help) {
    Option o;
    o.name = name;
    o.kind = Kind::kKeyAlias;
    o.metavar = metavar;
    o.help = help;
    o.key = key;
    return o;
  }
  static constexpr Option custom(const char* name, const char* metavar, CallFn fn, void* ctx, const char* help) {
    Option o;
    o.name = name;
    o.kind = Kind::kCall;
    o.metavar = metavar;
    o.help = help;
    o.call = fn;
    o.ctx = ctx;
    return o;
  }
};

// One key flag or --set on the command line: `key` is the key's "section.name" (a key flag) or the text
// before '=' (--set; key_len characters, not NUL-terminated), value the text after it.
struct KeyArg {
  const char* option = nullptr;  // "--nu", "--set"
  const char* key = nullptr;
  std::size_t key_len = 0;
  const char* value = nullptr;
};
inline constexpr std::size_t kMaxKeyArgs = 32;  // zero-initialised (static storage in .bss: 1 KiB)
struct KeyArgs {
  KeyArg arg[kMaxKeyArgs] = {};
  std::size_t count = 0;
};

// Which key-table options a program takes: the key flags and --set (every program that reads a robot
// configuration), or none (a program without one).
enum class Keys : unsigned char { kNone = 0, kAll };

// Parses argv[1..argc-1] against `opts` (+ the key flags, --set, -h/--help). kHelp: -h/--help was given
// (nothing printed); kUsage: one line printed.
[[nodiscard]] Status parse(const char* prog, int argc, char** argv, const Option* opts, std::size_t n_opts,
                           KeyArgs& keys, Keys which = Keys::kAll);
template <std::size_t N>
[[nodiscard]] Status parse(const char* prog, int argc, char** argv, const Option (&opts)[N], KeyArgs& keys,
                           Keys which = Keys::kAll) {
  return parse(prog, argc, argv, opts, N, keys, which);
}

// The option name nearest to a mistyped one over opts, the key flags and --set (Keys::kAll): the name for
// "unknown option '--nuu' (nearest: --nu; see --help)" of programs that loop over argv themselves.
[[nodiscard]] const char* nearest_option(const char* typed, const Option* opts, std::size_t n_opts, Keys which);

// The key name of a KeyArg as a NUL-terminated string in buf (false: longer than cap - 1).
bool key_text(const KeyArg& a, char* buf, std::size_t cap);

// Applies the key flags and --set in order over cfg (config::set_from_flag: the key's range, source
// "flag"). False after one line on stderr (the option, the key, the value and the range).
[[nodiscard]] bool apply(const char* prog, const KeyArgs& keys, config::RobotConfig& cfg);
// The same for one key (for callers that route other keys elsewhere, e.g. [plant] keys in host programs).
[[nodiscard]] bool apply_one(const char* prog, const KeyArg& a, config::RobotConfig& cfg);

// The usage text: "usage: SYNOPSIS", each option with its metavar, help and range, then (Keys::kAll) every
// key flag with its key, unit and range from the key table and --set.
// skip_flag: a key flag the program does not take (its own option of that name means something else).
void print_usage(std::FILE* f, const char* synopsis, const Option* opts, std::size_t n_opts, Keys which = Keys::kAll,
                 const char* skip_flag = nullptr);
template <std::size_t N>
void print_usage(std::FILE* f, const char* synopsis, const Option (&opts)[N], Keys which = Keys::kAll) {
  print_usage(f, synopsis, opts, N, which);
}

}  // namespace wmr::cli
