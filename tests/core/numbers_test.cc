// core/numbers: the locale-proof parsers accept the whole text or nothing, and the shortest
// formatting reads back as the same double.
#include "core/numbers.h"

#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "tests/support/testing.h"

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

TEST(Numbers, ShortestTextReadsBackTheSameDouble) {
  for (double v : {0.1, 145.631, -1e-300, 1.0 / 3.0, 6.02214076e23, 0.0}) {
    double back = 0;
    ASSERT_TRUE(ParseNumber(FormatShortest(v), back)) << FormatShortest(v);
    EXPECT_EQ(back, v);
  }
  EXPECT_EQ(FormatFixed(1.25, 6), "1.250000");
}

// Sets LC_NUMERIC to a decimal-comma locale: an installed one, else de_DE compiled by localedef
// into `dir` (glibc reads LOCPATH when it loads a locale). True when printf then writes "1,5".
bool UseDecimalCommaLocale(const std::filesystem::path& dir) {
  auto comma = [] {
    char printed[16];
    std::snprintf(printed, sizeof printed, "%.1f", 1.5);
    return std::string(printed) == "1,5";
  };
  for (const char* name : {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8"}) {
    if (std::setlocale(LC_NUMERIC, name) != nullptr && comma()) return true;
  }
  const std::string command =
      "localedef -i de_DE -f UTF-8 '" + (dir / "de_DE.UTF-8").string() + "' >/dev/null 2>&1";
  if (std::system(command.c_str()) != 0) return false;
  setenv("LOCPATH", dir.c_str(), 1);
  const bool ok = std::setlocale(LC_NUMERIC, "de_DE.UTF-8") != nullptr && comma();
  unsetenv("LOCPATH");
  return ok;
}

TEST(Numbers, ADecimalCommaLocaleChangesNothing) {
  const char* before = std::setlocale(LC_NUMERIC, nullptr);
  const std::string saved = before ? before : "C";
  facemo::testing::ScratchDir dir;
  if (!UseDecimalCommaLocale(dir.path())) {
    std::setlocale(LC_NUMERIC, saved.c_str());
    GTEST_SKIP() << "no decimal-comma locale: none installed, and localedef could not make de_DE "
                    "(Debian packages libc-bin and locales)";
  }
  double back = 0;
  EXPECT_EQ(FormatShortest(145.631), "145.631");
  EXPECT_EQ(FormatFixed(1.25, 2), "1.25");
  EXPECT_TRUE(ParseNumber("145.631", back));
  EXPECT_EQ(back, 145.631);
  EXPECT_FALSE(ParseNumber("145,631", back));
  std::setlocale(LC_NUMERIC, saved.c_str());
}

}  // namespace
}  // namespace facemo
