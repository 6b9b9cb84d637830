// The command-line layer (options.hpp). Robot code: no heap, messages into fixed buffers.
#include "firmware/config/options.hpp"

#include <cstring>

#include "hal/util/strict_number.hpp"

namespace wmr::cli {

namespace {

bool eq(const char* a, const char* b) { return std::strcmp(a, b) == 0; }
bool is_help(const char* a) { return eq(a, "-h") || eq(a, "--help"); }

}  // namespace

const char* nearest_option(const char* typed, const Option* opts, std::size_t n_opts, Keys which) {
  const char* best = "--help";
  std::size_t best_d = config::name_distance(typed, best);
  auto consider = [&](const char* name) {
    const std::size_t d = config::name_distance(typed, name);
    if (d < best_d) {
      best = name;
      best_d = d;
    }
  };
  for (std::size_t i = 0; i < n_opts; ++i) consider(opts[i].name);
  if (which == Keys::kAll) {
    consider("--set");
    for (std::size_t i = 0; i < config::flag_count(); ++i) consider(config::flag_name(i));
  }
  return best;
}

namespace {

bool take_program_option(const char* prog, const Option& o, const char* value) {
  switch (o.kind) {
    case Kind::kFlag:
      if (o.flag_out != nullptr) *o.flag_out = true;
      return true;
    case Kind::kText:
      if (o.text_out != nullptr) *o.text_out = value;
      return true;
    case Kind::kReal: {
      double v = 0.0;
      if (!util::take_double(prog, o.name, value, o.min, o.max, v)) return false;
      if (o.real_out != nullptr) *o.real_out = v;
      return true;
    }
    case Kind::kInt: {
      long long v = 0;
      if (!util::take_int(prog, o.name, value, static_cast<long long>(o.min), static_cast<long long>(o.max), v)) {
        return false;
      }
      if (o.int_out != nullptr) *o.int_out = v;
      return true;
    }
    case Kind::kCall:
      return o.call != nullptr && o.call(o.ctx, prog, o.name, value);
    case Kind::kKeyAlias:
      return false;  // parse() keeps it in KeyArgs
  }
  return false;
}

bool push(const char* prog, KeyArgs& keys, const KeyArg& a) {
  if (keys.count == kMaxKeyArgs) {
    std::fprintf(stderr, "%s: %s: at most %zu key flags and --set on one command line\n", prog, a.option, kMaxKeyArgs);
    return false;
  }
  keys.arg[keys.count++] = a;
  return true;
}

}  // namespace

Status parse(const char* prog, int argc, char** argv, const Option* opts, std::size_t n_opts, KeyArgs& keys,
             Keys which) {
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (is_help(a)) return Status::kHelp;
    const Option* o = nullptr;
    for (std::size_t j = 0; j < n_opts && o == nullptr; ++j) {
      if (eq(opts[j].name, a)) o = &opts[j];
    }
    const int flag = which == Keys::kAll && o == nullptr ? config::find_flag(a) : -1;
    const bool set = which == Keys::kAll && o == nullptr && eq(a, "--set");
    if (o == nullptr && flag < 0 && !set) {
      std::fprintf(stderr, "%s: unknown option '%s' (nearest: %s; see --help)\n", prog, a,
                   nearest_option(a, opts, n_opts, which));
      return Status::kUsage;
    }
    const bool takes_value = o == nullptr || o->metavar != nullptr;
    const char* value = nullptr;
    if (takes_value) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: %s: value is missing\n", prog, a);
        return Status::kUsage;
      }
      value = argv[++i];
    }
    KeyArg k;
    k.option = a;
    if (o != nullptr && o->kind == Kind::kKeyAlias) {
      k.key = o->key;
      k.key_len = std::strlen(o->key);
      k.value = value;
    } else if (o != nullptr) {
      if (!take_program_option(prog, *o, value)) return Status::kUsage;
      continue;
    } else if (flag >= 0) {
      k.key = config::flag_name(static_cast<std::size_t>(flag));
      k.key_len = 0;  // 0: a key flag (key_text() finds its key through the flag)
      k.value = value;
    } else {
      const char* eqs = std::strchr(value, '=');
      if (eqs == nullptr || eqs == value) {
        std::fprintf(stderr, "%s: --set: '%s' is not KEY=VALUE (e.g. --set controller.sofbc_nu=0.5)\n", prog, value);
        return Status::kUsage;
      }
      k.key = value;
      k.key_len = static_cast<std::size_t>(eqs - value);
      k.value = eqs + 1;
    }
    if (!push(prog, keys, k)) return Status::kUsage;
  }
  return Status::kOk;
}

bool key_text(const KeyArg& a, char* buf, std::size_t cap) {
  if (cap == 0) return false;
  if (a.key_len == 0) {  // a key flag: its key's "section.name"
    const int f = config::find_flag(a.key);
    if (f < 0) return false;
    const config::KeyInfo& ki =
        config::key_info(static_cast<std::size_t>(config::flag_key(static_cast<std::size_t>(f))));
    const int n = std::snprintf(buf, cap, "%s.%s", ki.section, ki.name);
    return n > 0 && static_cast<std::size_t>(n) < cap;
  }
  if (a.key_len + 1 > cap) return false;
  std::memcpy(buf, a.key, a.key_len);
  buf[a.key_len] = '\0';
  return true;
}

bool apply_one(const char* prog, const KeyArg& a, config::RobotConfig& cfg) {
  char key[config::kKeySectionChars + config::kKeyNameChars + 8] = {};
  if (!key_text(a, key, sizeof key) || config::find_key(key) < 0) {
    const int near = config::nearest_key(key);
    if (near >= 0) {
      const config::KeyInfo& ki = config::key_info(static_cast<std::size_t>(near));
      std::fprintf(stderr, "%s: %s: unknown key '%s' (nearest: %s.%s; keys: --print-config)\n", prog, a.option, key,
                   ki.section, ki.name);
    } else {
      std::fprintf(stderr, "%s: %s: unknown key '%s'\n", prog, a.option, key);
    }
    return false;
  }
  const config::KeyInfo& ki = config::key_info(static_cast<std::size_t>(config::find_key(key)));
  if (a.value == nullptr || *a.value == '\0') {
    if (ki.type == config::KeyType::kReal || ki.type == config::KeyType::kInt) {
      std::fprintf(stderr, "%s: %s (%s.%s): the value is empty (expected a number in [%.10g, %.10g]%s%s)\n", prog,
                   a.option, ki.section, ki.name, ki.min, ki.max, *ki.unit != '\0' ? " " : "", ki.unit);
    } else {
      std::fprintf(stderr, "%s: %s (%s.%s): the value is empty (expected %s)\n", prog, a.option, ki.section, ki.name,
                   ki.type == config::KeyType::kWord ? ki.words : "a text");
    }
    return false;
  }
  // Strict on the command line: no white space around the value (a file's line is trimmed, a flag is not).
  const std::size_t len = std::strlen(a.value);
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  if (space(a.value[0]) || space(a.value[len - 1])) {
    std::fprintf(stderr, "%s: %s (%s.%s): '%s' has white space around it (expected %s", prog, a.option, ki.section,
                 ki.name, a.value, ki.type == config::KeyType::kWord ? ki.words : "");
    if (ki.type == config::KeyType::kReal || ki.type == config::KeyType::kInt) {
      std::fprintf(stderr, "a number in [%.10g, %.10g]%s%s", ki.min, ki.max, *ki.unit != '\0' ? " " : "", ki.unit);
    }
    std::fprintf(stderr, ")\n");
    return false;
  }
  const config::ConfigResult r = config::set_from_flag(cfg, key, a.value);
  if (r.ok()) return true;
  // r.message: "NAME: 'VALUE' what (expected ...)" (robot_config.cpp apply_value)
  std::fprintf(stderr, "%s: %s (%s.%s): %s\n", prog, a.option, ki.section, ki.name, r.message);
  return false;
}

bool apply(const char* prog, const KeyArgs& keys, config::RobotConfig& cfg) {
  for (std::size_t i = 0; i < keys.count; ++i) {
    if (!apply_one(prog, keys.arg[i], cfg)) return false;
  }
  if (keys.count == 0) return true;
  const config::ConfigResult r = config::check_keys(cfg);
  if (!r.ok())
    std::fprintf(stderr, "%s: the flags: %s (a flag sets its key only: set the others too)\n", prog, r.message);
  return r.ok();
}

void print_usage(std::FILE* f, const char* synopsis, const Option* opts, std::size_t n_opts, Keys which,
                 const char* skip_flag) {
  std::fprintf(f, "usage: %s\n", synopsis);
  constexpr int kNameColumn = 34;
  for (std::size_t i = 0; i < n_opts; ++i) {
    const Option& o = opts[i];
    char head[96];
    std::snprintf(head, sizeof head, "%s%s%s", o.name, o.metavar != nullptr ? " " : "",
                  o.metavar != nullptr ? o.metavar : "");
    if (o.kind == Kind::kReal || o.kind == Kind::kInt) {
      std::fprintf(f, "  %-*s %s, in [%.10g, %.10g]\n", kNameColumn, head, o.help, o.min, o.max);
    } else {
      std::fprintf(f, "  %-*s %s\n", kNameColumn, head, o.help);
    }
  }
  if (which != Keys::kAll) return;
  std::fprintf(f, "  robot configuration (configs/README.md; over the --config file, in command-line order):\n");
  std::fprintf(f,
               "  %-*s any key, e.g. --set controller.sofbc_nu=0.5 (the file's parsing and range;\n"
               "  %-*s integers also in hex: 0x0A)\n",
               kNameColumn, "--set SECTION.KEY=VALUE", kNameColumn, "");
  for (std::size_t i = 0; i < config::flag_count(); ++i) {
    if (skip_flag != nullptr && eq(skip_flag, config::flag_name(i))) continue;
    const config::KeyInfo& ki = config::key_info(static_cast<std::size_t>(config::flag_key(i)));
    char head[96];
    std::snprintf(head, sizeof head, "%s %s", config::flag_name(i),
                  ki.type == config::KeyType::kWord   ? "WORD"
                  : ki.type == config::KeyType::kText ? "TEXT"
                                                      : "N");
    char range[96];
    if (ki.type == config::KeyType::kWord) {
      std::snprintf(range, sizeof range, "%s", ki.words);
    } else if (ki.type == config::KeyType::kText) {
      std::snprintf(range, sizeof range, "text");
    } else {
      std::snprintf(range, sizeof range, "[%.10g, %.10g]%s%s", ki.min, ki.max, *ki.unit != '\0' ? " " : "", ki.unit);
    }
    std::fprintf(f, "  %-*s = --set %s.%s: %s (%s)\n", kNameColumn, head, ki.section, ki.name, range, ki.help);
  }
}

}  // namespace wmr::cli
