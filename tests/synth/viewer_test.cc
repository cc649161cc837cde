// The synthesis viewer (synth/viewer.h) in a real browser: facemo-synth's viewer.html opened from
// disk in Debian's chromium, headless, driven by playwright-core (tests/synth/viewer_check.cjs):
// it loads with no console error, the morph weights three.js applies at t = 1.0 s are
// weights.csv's there, the speech is attached and plays as long as speech.wav, and the face at
// the widest opening differs, around the mouth, from the face at a closure.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/face_model.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "core/wav.h"
#include "synth/obj_head.h"
#include "synth/viewer.h"
#include "tests/support/testing.h"
#include "tests/synth/learned_models.h"

namespace facemo::synth {
namespace {

namespace fs = std::filesystem;
using facemo::testing::ScratchDir;
const fs::path kSource = FACEMO_SOURCE_DIR;

// tests/synth/viewer_check.cjs on one page: what it saw (its console errors checked here), or null
// when the check itself failed (a test failure recorded).
nlohmann::json CheckViewer(const fs::path& page, const fs::path& weights, const fs::path& shots) {
  const fs::path modules = kSource / ".tools/node_modules";
  const auto r = RunProcess({"env", "NODE_PATH=" + modules.string(), "node",
                             (kSource / "tests/synth/viewer_check.cjs").string(), page.string(),
                             weights.string(), shots.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (r.exit_code != 0) return nullptr;
  nlohmann::json seen = nlohmann::json::parse(r.out);
  EXPECT_TRUE(seen["errors"].empty()) << seen["errors"].dump(1);
  return seen;
}

TEST(Viewer, PlaysTheSynthesisInARealBrowser) {
  const fs::path modules = kSource / ".tools/node_modules";
  const fs::path chromium = "/usr/bin/chromium";
  if (!ProgramAvailable("node") || !fs::exists(modules / "playwright-core") ||
      !fs::exists(chromium))
    GTEST_SKIP() << "node, npm playwright-core (in .tools/) or Debian's chromium is not installed "
                    "(./facemo installs them)";
  ScratchDir dir;
  const auto session = std::string(FACEMO_LEARN_SESSION);
  ASSERT_EQ(facemo::testing::LearnCoartAndVisemes(session, dir.path()), "");
  const auto take = ListTakeFolders(session).back();
  const Take folder = ReadTakeFolder(take);
  const fs::path out = dir.path() / "synth";
  auto r = facemo::testing::RunFacemo(
      "synth", {"--text", folder.manifest.sentence, "--audio", (take / "take.wav").string(),
                "--coart", (dir.path() / "coart/coart.json").string(), "--visemes",
                (dir.path() / "visemes/key-visemes.json").string(), "--no-preview", "-q", "-o",
                out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(out / "viewer.html")) << r.err;
  // One file: nothing it needs is beside it or on the network (the check fails on any request
  // that does not succeed, and the page is opened from a folder holding nothing else).
  const fs::path alone = dir.path() / "alone";
  fs::create_directories(alone / "shots");
  fs::copy_file(out / "viewer.html", alone / "viewer.html");
  const nlohmann::json seen =
      CheckViewer(alone / "viewer.html", out / "weights.csv", alone / "shots");
  ASSERT_FALSE(seen.is_null());
  ASSERT_TRUE(seen["ready"].get<bool>()) << seen["error"];
  // three.js's influences at 1.0 s against weights.csv: the animation keys are 30 a second, so
  // 1.0 s is a key; weights.csv has 5 decimals and the glTF keys are float32.
  const auto& weights = seen["weights_at_1s"];
  EXPECT_GE(weights.size(), 10u) << weights.dump();
  double moving = 0;
  for (const auto& [name, pair] : weights.items()) {
    EXPECT_NEAR(pair[0].get<double>(), pair[1].get<double>(), 2e-5) << name;
    moving += pair[1].get<double>();
  }
  EXPECT_GT(moving, 0.05) << "the face should be moving at 1.0 s: " << weights.dump();
  // The speech: embedded, decoded by the browser, as long as speech.wav.
  const Audio speech = ReadAudio(out / "speech.wav");
  ASSERT_TRUE(seen["audio"].is_object()) << seen.dump();
  EXPECT_EQ(seen["audio"]["scheme"], "data:audio/wav;base64,");
  EXPECT_GE(seen["audio"]["readyState"].get<int>(), 1);
  EXPECT_NEAR(seen["audio"]["duration"].get<double>(), speech.duration_s(), 0.01);
  // An open vowel and a closure look different, around the mouth; the same moment twice does not.
  EXPECT_GT(seen["jaw_open"][0].get<double>(), seen["jaw_open"][1].get<double>() + 0.2);
  EXPECT_GT(seen["mouth_changed_fraction"].get<double>(), 0.02) << seen.dump();
  EXPECT_LT(seen["changed_fraction"].get<double>(), 0.2) << seen.dump();
  EXPECT_LT(seen["same_changed_fraction"].get<double>(), 0.001) << seen.dump();
  EXPECT_TRUE(fs::exists(alone / "shots/open.png") && fs::exists(alone / "shots/closed.png"));
  // Text alone: a silent viewer (no audio element left, nothing requested), playing by the
  // page's clock.
  r = facemo::testing::RunFacemo(
      "synth",
      {"--text", folder.manifest.sentence, "--coart", (dir.path() / "coart/coart.json").string(),
       "--visemes", (dir.path() / "visemes/key-visemes.json").string(), "--no-preview", "-q", "-o",
       (dir.path() / "silent").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "silent/speech.wav"));
  const nlohmann::json quiet = CheckViewer(dir.path() / "silent/viewer.html",
                                           dir.path() / "silent/weights.csv", alone / "shots");
  ASSERT_FALSE(quiet.is_null());
  EXPECT_TRUE(quiet["ready"].get<bool>()) << quiet["error"];
  EXPECT_TRUE(quiet["audio"].is_null()) << quiet.dump();
  // A real head with KTX2 textures (brunette-t's shrunk to 128 pixels, Basis ETC1S by
  // tests/synth/ktx2_head.mjs): the page carries the Basis transcoder and three.js transcodes
  // every base colour texture, with no console error and nothing fetched.
  const fs::path head = facemo::testing::SharedData("face/brunette-t.glb");
  if (head.empty() || !fs::exists(modules / "ktx2-encoder/package.json")) {
    std::printf("KTX2 head skipped: ../shared/data/face/brunette-t.glb or ktx2-encoder missing\n");
  } else {
    const fs::path small = dir.path() / "small.glb", ktx2 = dir.path() / "ktx2.glb";
    ASSERT_EQ(RunProcess({(modules / ".bin/gltf-transform").string(), "resize", head.string(),
                          small.string(), "--width", "128", "--height", "128"})
                  .exit_code,
              0);
    const auto encoded = RunProcess({"env", "NODE_PATH=" + modules.string(), "node",
                                     (kSource / "tests/synth/ktx2_head.mjs").string(),
                                     small.string(), ktx2.string(), "etc1s"});
    ASSERT_EQ(encoded.exit_code, 0) << encoded.err;
    r = facemo::testing::RunFacemo(
        "synth",
        {"--text", folder.manifest.sentence, "--coart", (dir.path() / "coart/coart.json").string(),
         "--visemes", (dir.path() / "visemes/key-visemes.json").string(), "--face", ktx2.string(),
         "--marker-vertices", (kSource / "fixtures/face/brunette-t.marker-vertices.json").string(),
         "--no-preview", "-q", "-o", (dir.path() / "ktx2").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const fs::path lone = dir.path() / "ktx2-alone";
    fs::create_directories(lone / "shots");
    fs::copy_file(dir.path() / "ktx2/viewer.html", lone / "viewer.html");
    const nlohmann::json shown =
        CheckViewer(lone / "viewer.html", dir.path() / "ktx2/weights.csv", lone / "shots");
    ASSERT_FALSE(shown.is_null());
    ASSERT_TRUE(shown["ready"].get<bool>()) << shown["error"];
    int compressed = 0;
    for (const auto& t : shown["textures"]) {
      EXPECT_TRUE(t["compressed"].get<bool>()) << t.dump();
      EXPECT_GT(t["width"].get<int>(), 0) << t.dump();
      compressed += t["compressed"].get<bool>();
    }
    EXPECT_GE(compressed, 4) << shown["textures"].dump();  // head, eyes, teeth at least
    EXPECT_GT(shown["mouth_changed_fraction"].get<double>(), 0.02) << shown.dump();
  }
  // With --no-viewer the page is not written.
  r = facemo::testing::RunFacemo(
      "synth",
      {"--text", folder.manifest.sentence, "--coart", (dir.path() / "coart/coart.json").string(),
       "--visemes", (dir.path() / "visemes/key-visemes.json").string(), "--no-preview",
       "--no-viewer", "-q", "-o", (dir.path() / "none").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "none/viewer.html"));
}

// A real head of each other maker plays in the browser: brunette-t (Ready Player Me, skinned, 17
// textures) re-textured in WebP, and Apple's ARKit face imported from its OBJ shapes (the KTX2
// head above is the third format), each given a jawOpen that opens and closes over two seconds
// and its viewer page: no console error, nothing fetched, three.js's jawOpen at 1.0 s what the
// animation says, the mouth seen to open. (A Chromium launch a head: two, not every head, for
// CI's time; rpm-avatar-2 shares brunette-t's maker and topology.)
TEST(Viewer, HeadsOfOtherMakersPlayInARealBrowser) {
  const fs::path modules = kSource / ".tools/node_modules";
  if (!ViewerAvailable() || !ProgramAvailable("node") || !fs::exists(modules / "playwright-core") ||
      !fs::exists("/usr/bin/chromium"))
    GTEST_SKIP() << "no viewer in this build, or node, playwright-core or chromium missing";
  const fs::path a = facemo::testing::SharedData("face/brunette-t.glb");
  const fs::path apple = facemo::testing::SharedData("face/arkit-reference");
  if (a.empty() || apple.empty())
    GTEST_SKIP() << "../shared/data/face (brunette-t, arkit-reference) is absent";
  ScratchDir dir;
  const std::vector<fs::path> heads = {dir.path() / "webp.glb", dir.path() / "arkit.glb"};
  ASSERT_EQ(RunProcess(
                {(modules / ".bin/gltf-transform").string(), "webp", a.string(), heads[0].string()})
                .exit_code,
            0);
  ImportObjOptions im;
  im.neutral = apple / "Neutral.obj";
  im.shapes = {apple};
  im.out = heads[1];
  RunImportObj(im);
  std::vector<float> times;
  Eigen::MatrixXf jaw(1, 61);
  for (int k = 0; k <= 60; ++k) {
    times.push_back(static_cast<float>(k) / 30.0f);
    jaw(0, k) = static_cast<float>(0.5 - 0.5 * std::cos(M_PI * k / 30.0));  // 0 -> 1 at 1 s -> 0
  }
  for (const auto& head : heads) {
    SCOPED_TRACE(head.filename().string());
    const fs::path out = dir.path() / head.stem();
    fs::create_directories(out / "shots");
    FaceModel face = FaceModel::Load(head);
    ASSERT_GT(face.AddWeightsAnimation("speech", {"jawOpen"}, times, jaw), 0);
    face.WriteGlb(out / "face.glb");
    std::string csv = "time_s,jawOpen\n";
    for (int k = 0; k <= 60; ++k)
      csv += std::to_string(times[static_cast<size_t>(k)]) + "," + std::to_string(jaw(0, k)) + "\n";
    WriteTextFileAtomically(out / "weights.csv", csv);
    ViewerContent c;
    c.title = head.filename().string();
    c.glb = out / "face.glb";
    c.animation = "speech";
    c.duration_s = 2.0;
    c.curve_names = {"jawOpen"};
    c.curves = jaw;
    WriteViewer(out / "viewer.html", c);
    const nlohmann::json seen =
        CheckViewer(out / "viewer.html", out / "weights.csv", out / "shots");
    ASSERT_FALSE(seen.is_null());
    ASSERT_TRUE(seen["ready"].get<bool>()) << seen["error"];
    ASSERT_TRUE(seen["weights_at_1s"].contains("jawOpen")) << seen.dump();
    EXPECT_NEAR(seen["weights_at_1s"]["jawOpen"][0].get<double>(), 1.0, 1e-4);
    EXPECT_GT(seen["mouth_changed_fraction"].get<double>(), 0.01) << seen.dump();
  }
}

}  // namespace
}  // namespace facemo::synth
