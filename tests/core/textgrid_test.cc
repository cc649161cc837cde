#include "core/textgrid.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/subprocess.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

// Montreal Forced Aligner's TextGrids (short and long layouts): tiers that tile the file without
// gaps or overlaps; words and phones tiers, except 61-70968-0000's single speaker tier "61".
TEST(TextGridReal, ReadsMfaOutputInBothLayouts) {
  FACEMO_REQUIRE_SHARED(dir, "align/mfa-tests");
  int files = 0;
  for (const char* name : {"acoustic_corpus", "cold_corpus", "61-70968-0000", "mfa_michael"}) {
    SCOPED_TRACE(name);
    const TextGrid g = ReadTextGrid(dir / (std::string(name) + ".TextGrid"));
    if (std::string(name) == "61-70968-0000") {
      ASSERT_EQ(g.tiers.size(), 1u);
      EXPECT_EQ(g.tiers[0].name, "61");
    } else {
      ASSERT_NE(g.Find("words"), nullptr);
      ASSERT_NE(g.Find("phones"), nullptr);
    }
    for (const auto& tier : g.tiers) {
      ASSERT_FALSE(tier.items.empty());
      EXPECT_NEAR(tier.items.front().start_s, tier.xmin_s, 1e-6);
      EXPECT_NEAR(tier.items.back().end_s, tier.xmax_s, 1e-6);
      for (size_t i = 1; i < tier.items.size(); ++i)
        EXPECT_NEAR(tier.items[i].start_s, tier.items[i - 1].end_s, 1e-6);
    }
    ++files;
  }
  EXPECT_EQ(files, 4);
  const TextGrid a = ReadTextGrid(dir / "acoustic_corpus.TextGrid");
  EXPECT_NEAR(a.xmax_s, 26.72325, 1e-9);
  EXPECT_EQ(a.Find("words")->items.size(), 71u);
  EXPECT_EQ(a.Find("words")->items[1].label, "this");
}

TEST(TextGrid, RoundTripQuotesPointsAndUtf16) {
  ScratchDir scratch;
  TextGrid g;
  g.xmax_s = 2.5;
  g.tiers.push_back({"words",
                     true,
                     0.0,
                     2.5,
                     {{0.0, 0.4, ""}, {0.4, 1.1, "say \"cheese\""}, {1.1, 2.5, "naïve"}}});
  g.tiers.push_back({"events", false, 0.0, 2.5, {{0.75, 0.75, "blink"}}});
  WriteTextGrid(scratch / "a.TextGrid", g);
  const TextGrid b = ReadTextGrid(scratch / "a.TextGrid");
  ASSERT_EQ(b.tiers.size(), 2u);
  EXPECT_EQ(b.tiers[0].items[1].label, "say \"cheese\"");
  EXPECT_EQ(b.tiers[0].items[2].label, "naïve");
  EXPECT_FALSE(b.tiers[1].interval);
  EXPECT_DOUBLE_EQ(b.tiers[1].items[0].start_s, 0.75);
  // The same file as Praat writes it when a label needs more than ASCII: UTF-16LE with a BOM.
  std::ifstream in(scratch / "a.TextGrid", std::ios::binary);
  const std::string utf8((std::istreambuf_iterator<char>(in)), {});
  std::string utf16 = "\xff\xfe";
  for (size_t i = 0; i < utf8.size(); ++i) {
    uint32_t c = static_cast<unsigned char>(utf8[i]);
    if (c == 0xc3) c = 0xc0 | (static_cast<unsigned char>(utf8[++i]) & 0x3f);  // the two-byte ï
    utf16 += static_cast<char>(c & 0xff);
    utf16 += static_cast<char>(c >> 8);
  }
  std::ofstream(scratch / "u.TextGrid", std::ios::binary) << utf16;
  EXPECT_EQ(ReadTextGrid(scratch / "u.TextGrid").tiers[0].items[2].label, "naïve");
}

// Praat itself (Debian's praat, headless with tests/core/dump_textgrid.praat) opens the TextGrid
// facemo writes with the same tiers, intervals, points, times and labels: quotes, UTF-8 and empty
// labels included. Also the aligner's kind of file: many short intervals with float times.
TEST(TextGridInterop, PraatReadsWhatFacemoWrites) {
  if (!ProgramAvailable("praat")) GTEST_SKIP() << "praat is not installed (./facemo installs it)";
  ScratchDir scratch;
  TextGrid g;
  g.xmax_s = 3.1;
  g.tiers.push_back({"words",
                     true,
                     0.0,
                     3.1,
                     {{0.0, 0.215963, ""},
                      {0.215963, 1.1, "say \"cheese\""},
                      {1.1, 2.5, "naïve café"},
                      {2.5, 3.1, ""}}});
  TextGridTier phones{"phones", true, 0.0, 3.1, {}};
  for (int i = 0; i < 31; ++i) phones.items.push_back({i * 0.1, (i + 1) * 0.1, i % 2 ? "AH" : "T"});
  phones.items.back().end_s = 3.1;
  g.tiers.push_back(phones);
  g.tiers.push_back({"events", false, 0.0, 3.1, {{0.75, 0.75, "blink"}, {2.0, 2.0, "mark 2"}}});
  WriteTextGrid(scratch / "a.TextGrid", g);
  const auto r = RunProcess(
      {"praat", "--run",
       (std::filesystem::path(FACEMO_SOURCE_DIR) / "tests/core/dump_textgrid.praat").string(),
       std::filesystem::absolute(scratch / "a.TextGrid").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream out(r.out);
  std::string line;
  std::getline(out, line);
  EXPECT_EQ(line, "tiers 3");
  for (const auto& tier : g.tiers) {
    std::getline(out, line);
    EXPECT_EQ(line, std::string(tier.interval ? "tier " : "points ") + tier.name + " " +
                        std::to_string(tier.items.size()));
    for (const auto& item : tier.items) {
      std::getline(out, line);
      std::istringstream fields(line);
      double a = 0, b = 0;
      fields >> a;
      if (tier.interval) fields >> b;
      std::string label;
      std::getline(fields, label);
      if (!label.empty() && label[0] == ' ') label.erase(0, 1);
      EXPECT_NEAR(a, item.start_s, 1e-6) << line;
      if (tier.interval) EXPECT_NEAR(b, item.end_s, 1e-6) << line;
      EXPECT_EQ(label, item.label) << line;
    }
  }
}

TEST(TextGrid, BadFilesNameWhatWasExpected) {
  ScratchDir scratch;
  std::ofstream(scratch / "x.TextGrid")
      << "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n999999999\n";
  EXPECT_THROW(ReadTextGrid(scratch / "x.TextGrid"), Error);  // a count the file cannot hold
  std::ofstream(scratch / "y.TextGrid") << "File type = \"ooTextFile\"\nObject class = \"Sound\"\n";
  try {
    ReadTextGrid(scratch / "y.TextGrid");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("TextGrid"), std::string::npos);
  }
}

}  // namespace
}  // namespace facemo
