#include "core/labels.h"

#include <fstream>

#include "core/error.h"
#include "core/subprocess.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

TEST(LabelsReal, HaskinsPhonesAndWords) {
  FACEMO_REQUIRE_SHARED(lab, "ema/haskins-f01/F01_B01_S01_R01_N.phones.lab");
  const auto phones = ReadLabelFile(lab);
  ASSERT_EQ(phones.size(), 29u);
  EXPECT_EQ(phones[1].label, "DH");
  EXPECT_DOUBLE_EQ(phones[1].start_s, 0.2);
  for (size_t i = 1; i < phones.size(); ++i)
    EXPECT_NEAR(phones[i].start_s, phones[i - 1].end_s, 1e-9);
}

TEST(Labels, HtkUnitsAndRoundTrips) {
  ScratchDir scratch;
  const std::vector<TimedLabel> l = {
      {0.0, 0.25, "sil"}, {0.25, 0.3125, "DH"}, {0.3125, 0.5, "two words"}};
  std::ofstream(scratch / "a.lab") << FormatHtkLabels(l);
  const auto htk = ReadHtkLabels(scratch / "a.lab");
  ASSERT_EQ(htk.size(), 3u);
  EXPECT_NEAR(htk[1].end_s, 0.3125, 1e-9);
  EXPECT_EQ(htk[2].label, "two words");
  std::ofstream(scratch / "b.lab") << FormatLabelFile(l);
  EXPECT_NEAR(ReadLabelFile(scratch / "b.lab")[2].end_s, 0.5, 1e-9);
  std::ofstream(scratch / "bad.lab") << "0.1 0.05 x\n";
  EXPECT_THROW(ReadLabelFile(scratch / "bad.lab"), Error);  // ends before it starts
}

// Festival's own .segs, written by the installed Festival.
TEST(Labels, FestivalSegs) {
  if (!ProgramAvailable("festival")) GTEST_SKIP() << "festival is not installed";
  ScratchDir scratch;
  std::ofstream(scratch / "s.scm")
      << "(voice_kal_diphone)\n(set! utt (utt.synth (Utterance Text \"Mend the coat.\")))\n"
         "(utt.save.segs utt \""
      << (scratch / "u.segs").string() << "\")\n";
  RunProcessChecked({"festival", "-b", (scratch / "s.scm").string()});
  const auto segs = ReadFestivalSegs(scratch / "u.segs");
  ASSERT_GE(segs.size(), 8u);  // pau m eh n d dh ax k ow t pau
  EXPECT_EQ(segs.front().label, "pau");
  EXPECT_EQ(segs.front().start_s, 0.0);
  for (size_t i = 1; i < segs.size(); ++i) EXPECT_EQ(segs[i].start_s, segs[i - 1].end_s);
  EXPECT_EQ(segs[1].label, "m");
}

}  // namespace
}  // namespace facemo
