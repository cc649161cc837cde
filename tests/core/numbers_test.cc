// core/numbers: the locale-proof parsers accept the whole text or nothing, and the shortest
// formatting reads back as the same double.
#include "core/numbers.h"

#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <limits>

namespace facemo {
namespace {

TEST(Numbers, ParsersTakeTheWholeTextOrNothing) {
  double d = 0;
  EXPECT_TRUE(ParseNumber(" +2.5\r\n", d));
  EXPECT_EQ(d, 2.5);
  EXPECT_TRUE(ParseNumber("-1e-3", d));
  EXPECT_EQ(d, -1e-3);
  for (const char* bad : {"", "  ", "+", "2.5mm", "2,5", "++1", "1 2"}) {
    EXPECT_FALSE(ParseNumber(bad, d)) << "'" << bad << "'";
  }
  int64_t i = 0;
  EXPECT_TRUE(ParseInteger(" +7 ", i));
  EXPECT_EQ(i, 7);
  EXPECT_TRUE(ParseInteger("-9223372036854775808", i));
  EXPECT_EQ(i, std::numeric_limits<int64_t>::min());
  // Out of range, fractions, exponents, trailing text: refused, never cut short.
  for (const char* bad : {"", "+", "12.5", "1e3", "12abc", "0x10", "9223372036854775808"}) {
    EXPECT_FALSE(ParseInteger(bad, i)) << "'" << bad << "'";
  }
}

TEST(Numbers, ShortestTextReadsBackTheSameDoubleInAnyLocale) {
  // A decimal-comma locale where the machine has one: to_chars/from_chars never consult it.
  const char* before = std::setlocale(LC_NUMERIC, nullptr);
  const std::string saved = before ? before : "C";
  std::setlocale(LC_NUMERIC, "de_DE.UTF-8");
  for (double v : {0.1, 145.631, -1e-300, 1.0 / 3.0, 6.02214076e23, 0.0}) {
    double back = 0;
    ASSERT_TRUE(ParseNumber(FormatShortest(v), back)) << FormatShortest(v);
    EXPECT_EQ(back, v);
  }
  EXPECT_EQ(FormatFixed(1.25, 6), "1.250000");
  std::setlocale(LC_NUMERIC, saved.c_str());
}

}  // namespace
}  // namespace facemo
