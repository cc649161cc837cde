// facemo-pairs on the performer's session: coverage of visemes and expressions, and every image is
// the video frame at the synced time (the performer's frames carry the mocap frame they show).
#include "preprocess/pairs.h"

#include <algorithm>
#include <fstream>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/labels.h"
#include "core/take.h"
#include "core/visemes.h"
#include "fixtures/performer/media.h"
#include "tests/support/testing.h"

namespace facemo::preprocess {
namespace {

using facemo::testing::ScratchDir;

TEST(PairsPerformer, CoverVisemesAndExpressionsWithTheSyncedVideoFrame) {
  const std::filesystem::path session = FACEMO_TEST_SESSION;
  if (!std::filesystem::exists(session / "performer.json"))
    GTEST_SKIP() << "the performer session was not made (festival missing?)";
  ScratchDir scratch;
  PairsOptions o;
  o.count = 30;
  o.blendshapes = {"jawOpen", "mouthClose", "mouthSmileLeft"};
  const auto takes = ListTakeFolders(session);
  const PairsSummary s = MakePairs(takes, scratch / "pairs", o);
  EXPECT_EQ(s.pairs, 30);
  EXPECT_EQ(s.expressions, 4);
  const nlohmann::json j = ReadJsonFile(scratch / "pairs" / "pairs.json");
  EXPECT_EQ(j["format"], "facemo-pairs");
  // Every viseme class spoken (at a phone middle the video shows) is among the pairs.
  const VisemeTable table = DefaultVisemeTable();
  std::set<std::string> spoken, paired;
  for (const auto& take : takes) {
    for (const TimedLabel& l : ReadLabelFile(take / "truth" / "phones.lab")) {
      if (l.label != "sil") spoken.insert(table.ClassOf(l.label));
    }
  }
  for (const auto& p : j["pairs"]) paired.insert(p["viseme"].get<std::string>());
  for (const auto& v : spoken)
    EXPECT_TRUE(paired.count(v)) << "viseme class " << v << " has no pair";
  // The image shows the mocap frame of its pair: the code strip holds that frame + 1 (the nearest
  // mocap frame to the video frame's instant: within one 120 Hz frame of the pair's).
  for (const auto& p : j["pairs"]) {
    const cv::Mat img = cv::imread((scratch / "pairs" / p["image"].get<std::string>()).string(),
                                   cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty());
    const int64_t code = fixtures::DecodeFrameCode(img.data, img.cols, img.rows, 1);
    ASSERT_GT(code, 0) << p["id"];
    EXPECT_NEAR(static_cast<double>(code - 1), p["mocap_frame_index"].get<double>(), 2.0)
        << p["id"];  // a video frame spans 4 mocap frames
  }
  // The weights table: one row per pair, one column per blendshape.
  std::ifstream w(scratch / "pairs" / "weights.csv");
  std::string header;
  std::getline(w, header);
  EXPECT_EQ(header, "pair_id,image,jawOpen,mouthClose,mouthSmileLeft");
  // Nothing is overwritten.
  const std::string exists = testing::ErrorMessage([&] { MakePairs(takes, scratch / "pairs", o); });
  EXPECT_NE(exists.find("nothing is overwritten"), std::string::npos) << exists;
}

TEST(PairsReal, BlendshapeNamesOfARealHead) {
  FACEMO_REQUIRE_SHARED(glb, "face/brunette-t.glb");
  const std::vector<std::string> names = ReadBlendshapeNames(glb);
  EXPECT_EQ(names.size(), 67u);  // 15 Oculus visemes + 52 ARKit blendshapes
  EXPECT_EQ(names.front(), "viseme_sil");
  EXPECT_NE(std::find(names.begin(), names.end(), "jawOpen"), names.end());
}

TEST(Visemes, DefaultTableAndEditableFile) {
  const VisemeTable t = DefaultVisemeTable();
  EXPECT_EQ(t.classes.size(), 13u);
  EXPECT_EQ(t.ClassOf("B"), "bilabial");
  EXPECT_EQ(t.ClassOf("AH0"), "open");  // stress digits ignored
  ScratchDir scratch;
  std::ofstream(scratch / "v.txt") << "lips: P B M\nopen: AA\n";
  EXPECT_EQ(ReadVisemeTable(scratch / "v.txt").ClassOf("M"), "lips");
  std::ofstream(scratch / "bad.txt") << "lips P B M\n";
  EXPECT_THROW(ReadVisemeTable(scratch / "bad.txt"), Error);
  std::ofstream(scratch / "twice.txt") << "a: P\nb: P\n";
  EXPECT_THROW(ReadVisemeTable(scratch / "twice.txt"), Error);
}

}  // namespace
}  // namespace facemo::preprocess
