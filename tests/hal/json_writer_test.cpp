// Unit tests of hal/util/json_writer.hpp: the layout, escaping, and the rule that no written document is
// invalid JSON (NaN and infinities become null, counted and warned about).
#include "hal/util/json_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

namespace wmr::util {
namespace {

TEST(JsonWriter, TopLevelMembersOnePerLineNestedInline) {  // the layout metrics.json and --stats use
  std::string s;
  JsonWriter<std::string> w(s, "doc");
  w.begin_object();
  w.number_pair("rms_e", 1.5, -2.0);
  w.begin_object("bus");
  w.unsigned_integer("tx_ok", 18446744073709551615ULL);
  w.boolean("up", true);
  w.end_object();
  w.number("t_final", 140.0);
  w.finish();
  EXPECT_EQ(s,
            "{\n  \"rms_e\": [1.5, -2],\n  \"bus\": {\"tx_ok\": 18446744073709551615, \"up\": true},\n"
            "  \"t_final\": 140\n}\n");
  EXPECT_EQ(w.non_finite(), 0U);
  EXPECT_FALSE(w.misused());
}

TEST(JsonWriter, NonFiniteNumbersAreNullAndCounted) {  // JSON has no NaN/Infinity: null instead
  std::string s;
  JsonWriter<std::string> w(s, "metrics.json");
  w.begin_object();
  w.number_pair("u_peak", 13.9, std::numeric_limits<double>::quiet_NaN());
  w.number("a", std::numeric_limits<double>::infinity());
  w.number("b", -std::numeric_limits<double>::infinity(), 3);
  w.finish();
  EXPECT_EQ(s, "{\n  \"u_peak\": [13.9, null],\n  \"a\": null,\n  \"b\": null\n}\n");
  EXPECT_EQ(w.non_finite(), 3U);
  EXPECT_EQ(s.find("nan"), std::string::npos);
  EXPECT_EQ(s.find("inf"), std::string::npos);
}

TEST(JsonWriter, NumbersRoundTripAndFixedDecimalsStayValid) {  // %.17g round-trips; %.Nf cannot overflow
  char buf[kJsonNumberChars];
  const double x = 0.1 + 0.2;
  format_json_number(buf, x);
  EXPECT_EQ(std::strtod(buf, nullptr), x);
  EXPECT_EQ(std::string(buf, format_json_number(buf, 12.34567, 3)), "12.346");
  // A huge value in fixed notation would not fit: it falls back to %.17g (valid JSON, no truncation).
  EXPECT_EQ(std::string(buf, format_json_number(buf, 1e300, 3)), "1.0000000000000001e+300");
  EXPECT_EQ(std::string(buf, format_json_number(buf, -0.0)), "-0");
}

TEST(JsonWriter, StringsAreEscaped) {  // quote, backslash and control characters
  std::string s;
  JsonWriter<std::string> w(s, "doc");
  w.begin_object();
  w.string("k", std::string_view("a\"b\\c\n\x01", 7));
  w.finish();
  EXPECT_EQ(s, "{\n  \"k\": \"a\\\"b\\\\c\\u000a\\u0001\"\n}\n");
}

TEST(JsonWriter, EmptyObjectAndUnbalancedUseIsReported) {
  std::string s;
  JsonWriter<std::string> w(s, "doc");
  w.begin_object();
  w.finish();
  EXPECT_EQ(s, "{}\n");
  JsonWriter<std::string> bad(s, "doc");
  bad.end_object();
  EXPECT_TRUE(bad.misused());
}

TEST(JsonWriter, FileSinkReportsAFailedWrite) {  // "ok" after a failed write is a bug
  std::FILE* full = std::fopen("/dev/full", "w");
  if (full == nullptr) GTEST_SKIP() << "no /dev/full";
  std::setvbuf(full, nullptr, _IONBF, 0);  // unbuffered: the write itself fails
  JsonFileSink sink{full};
  JsonWriter<JsonFileSink> w(sink, "doc");
  w.begin_object();
  w.number("x", 1.0);
  w.finish();
  EXPECT_TRUE(sink.failed());
  std::fclose(full);
}

}  // namespace
}  // namespace wmr::util
