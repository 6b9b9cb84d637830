// Strict parsing of numbers from command lines and configuration text, for every program of the tree
// (firmware included: no heap, no exceptions, no locale-dependent surprises).
//
//   double tf_s = 0.0;
//   if (!util::take_double("wmr-sim", "--tf", argv[i], 1e-3, 1e6, tf_s)) return 2;
//
// A value is accepted only when the WHOLE token is a number of the expected kind, it is finite, and it
// lies within the option's documented range [min, max] (both inclusive):
//  - decimal only: an optional sign, digits, for reals an optional fraction and exponent. No leading or
//    trailing white space, no hex ("0x10", "0x1p3"), no "nan"/"inf"/"infinity", no empty string;
//  - integers: no fraction or exponent; unsigned integers take no sign ("-1" is not 2^64 - 1);
//  - overflow and underflow (strtod/strtoll ERANGE, e.g. 1e999 or 1e-400) are errors, not clamped.
// take_*() print exactly one line on failure, naming the program, the option, the text and the range:
//   wmr-sim: --tf: 'inf' is not a finite number (expected a number in [0.001, 1e+06])
// and callers exit with status 2 (usage error).
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace wmr::util {

enum class NumberError : std::uint8_t {
  kOk = 0,
  kMissing,     // no token at all (nullptr or "")
  kSyntax,      // not a decimal number of the expected kind (letters, white space, hex, trailing text)
  kNonFinite,   // nan, inf, or beyond the type's range (overflow/underflow)
  kOutOfRange,  // a number, but outside [min, max]
};

[[nodiscard]] constexpr const char* to_string(NumberError e) {
  switch (e) {
    case NumberError::kOk:
      return "ok";
    case NumberError::kMissing:
      return "is missing";
    case NumberError::kSyntax:
      return "is not a number";
    case NumberError::kNonFinite:
      return "is not a finite number";
    case NumberError::kOutOfRange:
      return "is out of range";
  }
  return "is invalid";
}

namespace detail {

[[nodiscard]] constexpr bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Checks the token's shape: [sign] digits [. digits] [e|E [sign] digits] (reals), [sign] digits (integers).
[[nodiscard]] constexpr bool decimal_shape(const char* s, bool allow_sign, bool allow_real) {
  const char* p = s;
  if (*p == '+' || *p == '-') {
    if (!allow_sign) return false;
    ++p;
  }
  int int_digits = 0;
  while (is_digit(*p)) {
    ++p;
    ++int_digits;
  }
  int frac_digits = 0;
  if (allow_real && *p == '.') {
    ++p;
    while (is_digit(*p)) {
      ++p;
      ++frac_digits;
    }
  }
  if (int_digits + frac_digits == 0) return false;
  if (allow_real && (*p == 'e' || *p == 'E')) {
    ++p;
    if (*p == '+' || *p == '-') ++p;
    int exp_digits = 0;
    while (is_digit(*p)) {
      ++p;
      ++exp_digits;
    }
    if (exp_digits == 0) return false;
  }
  return *p == '\0';
}

[[nodiscard]] inline bool looks_non_finite(const char* s) {
  const char* p = (*s == '+' || *s == '-') ? s + 1 : s;
  const char c = *p;
  return c == 'n' || c == 'N' || c == 'i' || c == 'I';
}

}  // namespace detail

[[nodiscard]] inline NumberError parse_double(const char* text, double min, double max, double& out) {
  if (text == nullptr || *text == '\0') return NumberError::kMissing;
  if (!detail::decimal_shape(text, true, true)) {
    return detail::looks_non_finite(text) ? NumberError::kNonFinite : NumberError::kSyntax;
  }
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0') return NumberError::kSyntax;
  if (errno == ERANGE || !std::isfinite(v)) return NumberError::kNonFinite;
  if (!(v >= min && v <= max)) return NumberError::kOutOfRange;
  out = v;
  return NumberError::kOk;
}

[[nodiscard]] inline NumberError parse_int(const char* text, long long min, long long max, long long& out) {
  if (text == nullptr || *text == '\0') return NumberError::kMissing;
  if (!detail::decimal_shape(text, true, false)) return NumberError::kSyntax;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0') return NumberError::kSyntax;
  if (errno == ERANGE) return NumberError::kOutOfRange;
  if (v < min || v > max) return NumberError::kOutOfRange;
  out = v;
  return NumberError::kOk;
}

[[nodiscard]] inline NumberError parse_uint(const char* text, unsigned long long min, unsigned long long max,
                                            unsigned long long& out) {
  if (text == nullptr || *text == '\0') return NumberError::kMissing;
  if (!detail::decimal_shape(text, false, false)) return NumberError::kSyntax;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text, &end, 10);
  if (end == text || *end != '\0') return NumberError::kSyntax;
  if (errno == ERANGE) return NumberError::kOutOfRange;
  if (v < min || v > max) return NumberError::kOutOfRange;
  out = v;
  return NumberError::kOk;
}

// The one-line message for a rejected value (see the file comment). prog and option may not be null.
inline void print_number_error(std::FILE* f, const char* prog, const char* option, const char* text, NumberError e,
                               const char* expected, double min, double max) {
  std::fprintf(f, "%s: %s: '%s' %s (expected %s in [%.10g, %.10g])\n", prog, option, text == nullptr ? "" : text,
               to_string(e), expected, min, max);
}

// Parse, or print the one-line message and return false (the caller exits 2).
[[nodiscard]] inline bool take_double(const char* prog, const char* option, const char* text, double min, double max,
                                      double& out) {
  const NumberError e = parse_double(text, min, max, out);
  if (e == NumberError::kOk) return true;
  print_number_error(stderr, prog, option, text, e, "a number", min, max);
  return false;
}

template <typename T>
[[nodiscard]] inline bool take_int(const char* prog, const char* option, const char* text, long long min, long long max,
                                   T& out) {
  long long v = 0;
  const NumberError e = parse_int(text, min, max, v);
  if (e == NumberError::kOk) {
    out = static_cast<T>(v);
    return true;
  }
  std::fprintf(stderr, "%s: %s: '%s' %s (expected an integer in [%lld, %lld])\n", prog, option,
               text == nullptr ? "" : text, to_string(e), min, max);
  return false;
}

template <typename T>
[[nodiscard]] inline bool take_uint(const char* prog, const char* option, const char* text, unsigned long long min,
                                    unsigned long long max, T& out) {
  unsigned long long v = 0;
  const NumberError e = parse_uint(text, min, max, v);
  if (e == NumberError::kOk) {
    out = static_cast<T>(v);
    return true;
  }
  std::fprintf(stderr, "%s: %s: '%s' %s (expected a whole number in [%llu, %llu])\n", prog, option,
               text == nullptr ? "" : text, to_string(e), min, max);
  return false;
}

}  // namespace wmr::util
