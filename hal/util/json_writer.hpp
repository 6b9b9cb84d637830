// One small JSON writer for every JSON file the project writes (host programs and the firmware's
// --stats file alike): no heap, no exceptions, no iostreams, so firmware code may use it.
//
// The rule it enforces: a written JSON document is always valid JSON. JSON has no NaN or infinity, so a
// non-finite number is written as `null` and a one-line warning naming the document and the key goes to
// stderr ("warning: metrics.json: u_peak[1] is nan, written as null"); non_finite() counts them so a
// program may also fail. Strings are escaped (quote, backslash, control characters).
//
// Layout: members of the top-level object one per line (two-space indent), nested objects and arrays on
// one line: {"a": 1, "b": [1, 2]}.
//
// The sink is any object with `append(const char* text, std::size_t n)`: std::string for host code (a
// string document), JsonFileSink for a FILE*.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string_view>

namespace wmr::util {

inline constexpr std::size_t kJsonNumberChars = 40;

// x as JSON text into buf: "%.17g" (round-trips every double) when fixed_decimals < 0, else "%.Nf"
// (N <= 9; magnitudes >= 1e15 fall back to %.17g so the text always fits); "null" when x is NaN or
// infinite. Returns the length (buf is NUL-terminated).
inline std::size_t format_json_number(char (&buf)[kJsonNumberChars], double x, int fixed_decimals = -1) {
  int n = 0;
  if (!std::isfinite(x)) {
    n = std::snprintf(buf, sizeof buf, "null");
  } else if (fixed_decimals >= 0 && fixed_decimals <= 9 && std::fabs(x) < 1e15) {
    n = std::snprintf(buf, sizeof buf, "%.*f", fixed_decimals, x);
  } else {
    n = std::snprintf(buf, sizeof buf, "%.17g", x);
  }
  return n < 0 ? 0 : static_cast<std::size_t>(n);
}

// A sink for JsonWriter that writes to a FILE*; failed() after any short write.
struct JsonFileSink {
  std::FILE* file = nullptr;
  bool write_failed = false;
  void append(const char* text, std::size_t n) {
    if (file == nullptr || std::fwrite(text, 1, n, file) != n) write_failed = true;
  }
  [[nodiscard]] bool failed() const { return write_failed || file == nullptr || std::ferror(file) != 0; }
};

template <class Sink>
class JsonWriter {
 public:
  static constexpr int kMaxDepth = 8;

  // document: the name used in warnings (e.g. "metrics.json"); must outlive the writer, as must keys.
  JsonWriter(Sink& sink, const char* document) : sink_(sink), document_(document) {}

  void begin_object(const char* key = nullptr) { open(key, '{'); }
  void end_object() { close('}'); }
  void begin_array(const char* key = nullptr) { open(key, '['); }
  void end_array() { close(']'); }

  // A number (key nullptr inside an array). Non-finite: null and a warning.
  void number(const char* key, double x, int fixed_decimals = -1) {
    member(key);
    char buf[kJsonNumberChars];
    const std::size_t n = format_json_number(buf, x, fixed_decimals);
    sink_.append(buf, n);
    if (!std::isfinite(x)) warn_non_finite(key, x);
  }
  void unsigned_integer(const char* key, std::uint64_t v) {
    member(key);
    char buf[kJsonNumberChars];
    const int n = std::snprintf(buf, sizeof buf, "%llu", static_cast<unsigned long long>(v));
    sink_.append(buf, n < 0 ? 0 : static_cast<std::size_t>(n));
  }
  void boolean(const char* key, bool v) {
    member(key);
    raw(v ? "true" : "false");
  }
  void string(const char* key, std::string_view s) {
    member(key);
    quoted(s);
  }
  // [a, b] under key: the common case of a two-component vector.
  void number_pair(const char* key, double a, double b) {
    begin_array(key);
    number(nullptr, a);
    number(nullptr, b);
    end_array();
  }

  // Closes every open container and ends the document with a newline.
  void finish() {
    while (depth_ > 0) close(kind_[depth_ - 1] == '{' ? '}' : ']');
    raw("\n");
  }

  [[nodiscard]] unsigned non_finite() const { return non_finite_; }
  [[nodiscard]] bool misused() const { return misused_; }  // unbalanced close or too deep

 private:
  void raw(const char* s) { sink_.append(s, std::char_traits<char>::length(s)); }

  void quoted(std::string_view s) {
    raw("\"");
    for (const char c : s) {
      const auto u = static_cast<unsigned char>(c);
      if (c == '"') {
        raw("\\\"");
      } else if (c == '\\') {
        raw("\\\\");
      } else if (u < 0x20) {
        char esc[8];
        const int n = std::snprintf(esc, sizeof esc, "\\u%04x", static_cast<unsigned>(u));
        sink_.append(esc, n < 0 ? 0 : static_cast<std::size_t>(n));
      } else {
        sink_.append(&c, 1);
      }
    }
    raw("\"");
  }

  // Separator, indentation and key of the next value in the current container.
  void member(const char* key) {
    if (depth_ > 0) {
      const bool first = count_[depth_ - 1] == 0;
      if (depth_ == 1) {
        raw(first ? "\n  " : ",\n  ");
      } else if (!first) {
        raw(", ");
      }
      ++count_[depth_ - 1];
      if (kind_[depth_ - 1] == '{') {
        quoted(key != nullptr ? std::string_view(key) : std::string_view("?"));
        raw(": ");
        if (key == nullptr) misused_ = true;
      }
    }
  }

  void open(const char* key, char kind) {
    member(key);
    if (depth_ >= kMaxDepth) {
      misused_ = true;
      return;
    }
    const char text[2] = {kind, '\0'};
    raw(text);
    kind_[depth_] = kind;
    key_[depth_] = key;
    count_[depth_] = 0;
    ++depth_;
  }

  void close(char kind) {
    if (depth_ == 0) {
      misused_ = true;
      return;
    }
    --depth_;
    if (depth_ == 0 && count_[0] > 0) raw("\n");
    const char text[2] = {kind, '\0'};
    raw(text);
  }

  void warn_non_finite(const char* key, double x) {
    ++non_finite_;
    const char* what = std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
    if (key != nullptr || depth_ == 0) {
      std::fprintf(stderr, "warning: %s: %s is %s, written as null\n", document_, key != nullptr ? key : "value", what);
    } else {
      // An array element: name it by the array's key and its index.
      const char* parent = key_[depth_ - 1] != nullptr ? key_[depth_ - 1] : "array";
      std::fprintf(stderr, "warning: %s: %s[%u] is %s, written as null\n", document_, parent, count_[depth_ - 1] - 1,
                   what);
    }
  }

  Sink& sink_;
  const char* document_;
  int depth_ = 0;
  char kind_[kMaxDepth] = {};
  const char* key_[kMaxDepth] = {};
  unsigned count_[kMaxDepth] = {};
  unsigned non_finite_ = 0;
  bool misused_ = false;
};

}  // namespace wmr::util
