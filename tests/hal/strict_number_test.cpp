// hal/util/strict_number.hpp: whole token, decimal, finite, within the documented range; nothing else.
#include "hal/util/strict_number.hpp"

#include <gtest/gtest.h>

#include <climits>
#include <cmath>

namespace {

using wmr::util::NumberError;
using wmr::util::parse_double;
using wmr::util::parse_int;
using wmr::util::parse_uint;

TEST(StrictNumber, DoubleAcceptsDecimalForms) {
  double v = -1.0;
  EXPECT_EQ(parse_double("1.5", -10, 10, v), NumberError::kOk);
  EXPECT_EQ(v, 1.5);
  EXPECT_EQ(parse_double("-2", -10, 10, v), NumberError::kOk);
  EXPECT_EQ(v, -2.0);
  EXPECT_EQ(parse_double("+.5", -10, 10, v), NumberError::kOk);
  EXPECT_EQ(v, 0.5);
  EXPECT_EQ(parse_double("3.", -10, 10, v), NumberError::kOk);
  EXPECT_EQ(v, 3.0);
  EXPECT_EQ(parse_double("1e-3", 0, 10, v), NumberError::kOk);
  EXPECT_EQ(v, 1e-3);
  EXPECT_EQ(parse_double("2.5E+1", 0, 100, v), NumberError::kOk);
  EXPECT_EQ(v, 25.0);
}

TEST(StrictNumber, DoubleRejectsEverythingElseAndLeavesOutAlone) {
  const char* bad_syntax[] = {"abc", " 1", "1 ", "1x",   "0x10", "0x1p3", "1e",
                              "e5",  ".",  "-",  "1..2", "1e+",  "--1",   "1,5"};
  for (const char* s : bad_syntax) {
    double v = 7.0;
    EXPECT_EQ(parse_double(s, -1e9, 1e9, v), NumberError::kSyntax) << s;
    EXPECT_EQ(v, 7.0) << s;
  }
  const char* non_finite[] = {"nan", "NaN", "-nan", "inf", "+inf", "-Infinity", "1e999", "-1e400", "1e-400"};
  for (const char* s : non_finite) {
    double v = 7.0;
    EXPECT_EQ(parse_double(s, -1e300, 1e300, v), NumberError::kNonFinite) << s;
    EXPECT_EQ(v, 7.0) << s;
  }
  double v = 7.0;
  EXPECT_EQ(parse_double(nullptr, 0, 1, v), NumberError::kMissing);
  EXPECT_EQ(parse_double("", 0, 1, v), NumberError::kMissing);
  EXPECT_EQ(parse_double("1e12", 0, 1e6, v), NumberError::kOutOfRange);
  EXPECT_EQ(parse_double("1e-300", 1e-6, 1, v), NumberError::kOutOfRange);
  EXPECT_EQ(parse_double("-0.5", 0, 1, v), NumberError::kOutOfRange);
  EXPECT_EQ(v, 7.0);
  EXPECT_EQ(parse_double("1", 1, 1, v), NumberError::kOk);  // bounds are inclusive
}

TEST(StrictNumber, SignedIntegers) {
  long long v = 0;
  EXPECT_EQ(parse_int("-12", -100, 100, v), NumberError::kOk);
  EXPECT_EQ(v, -12);
  EXPECT_EQ(parse_int("1.5", -100, 100, v), NumberError::kSyntax);
  EXPECT_EQ(parse_int("1e3", -100, 10000, v), NumberError::kSyntax);
  EXPECT_EQ(parse_int("9223372036854775808", LLONG_MIN, LLONG_MAX, v), NumberError::kOutOfRange);
  EXPECT_EQ(parse_int("9223372036855", 1, 3'600'000, v), NumberError::kOutOfRange);
  EXPECT_EQ(v, -12);
}

TEST(StrictNumber, UnsignedIntegersTakeNoSign) {
  unsigned long long v = 5;
  EXPECT_EQ(parse_uint("18446744073709551615", 0, ULLONG_MAX, v), NumberError::kOk);
  EXPECT_EQ(v, ULLONG_MAX);
  EXPECT_EQ(parse_uint("18446744073709551616", 0, ULLONG_MAX, v), NumberError::kOutOfRange);
  EXPECT_EQ(parse_uint("-1", 0, ULLONG_MAX, v), NumberError::kSyntax);
  EXPECT_EQ(parse_uint("+1", 0, ULLONG_MAX, v), NumberError::kSyntax);
  EXPECT_EQ(parse_uint("abc", 0, ULLONG_MAX, v), NumberError::kSyntax);
  EXPECT_EQ(parse_uint("4398046511104", 1, 1u << 24, v), NumberError::kOutOfRange);
}

TEST(StrictNumber, TakePrintsOneLineNamingTheOption) {
  double v = 0.0;
  testing::internal::CaptureStderr();
  EXPECT_FALSE(wmr::util::take_double("prog", "--tf", "inf", 0.001, 1e6, v));
  const std::string msg = testing::internal::GetCapturedStderr();
  EXPECT_NE(msg.find("prog: --tf: 'inf'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[0.001, 1000000]"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), msg.size() - 1) << msg;  // exactly one line
  int n = 0;
  testing::internal::CaptureStderr();
  EXPECT_FALSE(wmr::util::take_uint("prog", "--count", "abc", 1, 100, n));
  EXPECT_NE(testing::internal::GetCapturedStderr().find("--count: 'abc' is not a number"), std::string::npos);
  EXPECT_TRUE(wmr::util::take_int("prog", "--n", "42", 1, 100, n));
  EXPECT_EQ(n, 42);
}

}  // namespace
