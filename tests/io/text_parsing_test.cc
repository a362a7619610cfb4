// Tests of the strict number/timestamp parsing and the table reader.
#include "dvio/io/text_parsing.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "tests/support/temp_dir.h"

namespace dvio {
namespace {

TEST(ParseDouble, AcceptsWholeTokensOnly) {
  double v = 0;
  EXPECT_TRUE(ParseDouble(" 1.5 ", &v));
  EXPECT_EQ(v, 1.5);
  EXPECT_TRUE(ParseDouble("+2e-3", &v));
  EXPECT_EQ(v, 2e-3);
  EXPECT_TRUE(ParseDouble("-0.28340811", &v));
  EXPECT_EQ(v, -0.28340811);
  EXPECT_FALSE(ParseDouble("1.5abc", &v));
  EXPECT_FALSE(ParseDouble("", &v));
  EXPECT_FALSE(ParseDouble("1,5", &v));
  EXPECT_FALSE(ParseDouble("++1", &v));
  EXPECT_FALSE(ParseDouble("1e999", &v));
  EXPECT_TRUE(ParseDouble("nan", &v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(ParseDouble("-inf", &v));
  EXPECT_TRUE(std::isinf(v));
}

TEST(ParseScaledDecimal, ExactSecondsToNanoseconds) {
  ParsedNumber n;
  ASSERT_TRUE(ParseScaledDecimal("1403715274.30214", 9, &n));
  EXPECT_EQ(n.value, 1403715274302140000LL);
  EXPECT_TRUE(n.exact);
  ASSERT_TRUE(ParseScaledDecimal("1.403715278958106041e+09", 9, &n));
  EXPECT_EQ(n.value, 1403715278958106041LL);
  ASSERT_TRUE(ParseScaledDecimal("0.0000000015", 9, &n));  // rounds half away from zero
  EXPECT_EQ(n.value, 2);
  EXPECT_FALSE(n.exact);
  ASSERT_TRUE(ParseScaledDecimal("-1.5", 0, &n));
  EXPECT_EQ(n.value, -2);
  ASSERT_TRUE(ParseScaledDecimal("9223372036854775807", 0, &n));
  EXPECT_EQ(n.value, 9223372036854775807LL);
  EXPECT_FALSE(ParseScaledDecimal("9223372036854775808", 0, &n));
  EXPECT_FALSE(ParseScaledDecimal("1e30", 0, &n));
  EXPECT_FALSE(ParseScaledDecimal("1.2.3", 0, &n));
  EXPECT_FALSE(ParseScaledDecimal("e5", 0, &n));
  EXPECT_FALSE(ParseScaledDecimal("1e", 0, &n));
  ASSERT_TRUE(ParseScaledDecimal("0e99999999", 0, &n));
  EXPECT_EQ(n.value, 0);
}

TEST(ParseTimestampNs, RefusesSpreadsheetNotationByDefault) {
  int64_t t = 0;
  std::string why, warning;
  EXPECT_TRUE(ParseTimestampNs("1403715273262142976", {}, &t, &why, &warning));
  EXPECT_EQ(t, 1403715273262142976LL);
  EXPECT_FALSE(ParseTimestampNs("1.40363657975856E+018", {}, &t, &why, &warning));
  EXPECT_NE(why.find("floating-point notation"), std::string::npos) << why;
  EXPECT_NE(why.find("15 significant digits"), std::string::npos) << why;
  TimestampParseOptions allow;
  allow.allow_float_notation = true;
  why.clear();
  EXPECT_TRUE(ParseTimestampNs("1.40363657975856E+018", allow, &t, &why, &warning));
  EXPECT_EQ(t, 1403636579758560000LL);
  EXPECT_FALSE(warning.empty());
  EXPECT_FALSE(ParseTimestampNs("1.5", allow, &t, &why, &warning));  // not whole ns
  EXPECT_FALSE(ParseTimestampNs("-5", {}, &t, &why, &warning));
  EXPECT_FALSE(ParseTimestampNs("12ab", {}, &t, &why, &warning));
  EXPECT_FALSE(ParseTimestampNs("", {}, &t, &why, &warning));
}

TEST(SplitFields, CommaAndWhitespace) {
  auto f = SplitFields(" 1, 2 ,,3 ");
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[1], "2");
  EXPECT_EQ(f[2], "");
  f = SplitFields("1 \t2   3\r");
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[2], "3");
}

TEST(TableReader, SkipsCommentsBlankLinesAndHandlesCrlf) {
  testing::TempDir dir;
  const std::string path = dir.Write("t.csv", "\xEF\xBB\xBF#header\r\n\r\n1,2\r\n  # note\n3,4");
  TableReader reader(path);
  ASSERT_TRUE(reader.Next());
  EXPECT_EQ(reader.line_number(), 3);
  EXPECT_EQ(reader.fields()[1], "2");
  ASSERT_TRUE(reader.Next());
  EXPECT_EQ(reader.line_number(), 5);
  EXPECT_FALSE(reader.Next());
}

TEST(TableReader, MissingFileAndDirectoryNamed) {
  testing::TempDir dir;
  DVIO_EXPECT_THROW_WITH(TableReader(dir.Path("nope.csv")), dir.Path("nope.csv"), "cannot open");
  DVIO_EXPECT_THROW_WITH(TableReader(dir.Path()), "is a directory");
}

}  // namespace
}  // namespace dvio
