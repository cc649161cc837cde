// learn on the performer's session (made once per ctest run by learn_session_setup): the learned
// co-articulation model on held-out sentences against linear and cosine interpolation, the
// expression space, the key visemes, and facemo-learn itself.
#include <gtest/gtest.h>

#include <functional>

#include <Eigen/Dense>
#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/stages.h"
#include "tests/support/testing.h"

namespace facemo::learn {
namespace {

using facemo::testing::ScratchDir;

// The performer: 30 neutral sentences through clean, normalize (onto the first take's head frame)
// and align (make_session.sh); the last five held out.
TEST(Coarticulation, PerformerHeldOutSentencesBeatInterpolation) {
  const std::filesystem::path session = FACEMO_LEARN_SESSION;
  ASSERT_TRUE(std::filesystem::exists(session)) << "made by the learn_session_setup test";
  std::vector<LipTake> takes;
  for (const auto& f : ListTakeFolders(session))
    takes.push_back(ReadLipTake(f, DefaultLipMarkers()));
  ASSERT_EQ(takes.size(), 30u);
  std::vector<LipTake> held(takes.end() - 5, takes.end());
  takes.resize(25);
  const CoarticulationModel m = LearnCoarticulation(takes, CoartOptions{});
  // Measured (one head frame for the session): 96.0 % kept by 5 components, degree 3 chosen,
  // held out 1.803 (learned) vs 1.992 (linear) and 2.021 (cosine) in coefficients,
  // 0.701 / 0.751 / 0.759 mm in positions.
  EXPECT_GT(m.pca.explained(), 0.90);
  EXPECT_GT(m.diphones.size(), 250u);
  const auto e = EvaluateReconstruction(m, held);
  EXPECT_GT(e.frames, 1000);
  EXPECT_LT(e.learned_coeff, 0.95 * e.linear_coeff);
  EXPECT_LT(e.learned_coeff, 0.95 * e.cosine_coeff);
  EXPECT_LT(e.learned_mm, e.linear_mm);
  EXPECT_LT(e.learned_mm, 1.2);
}

// The performer's 12 sentences x 4 expressions (make_session.sh).
TEST(ExpressionSpace, PerformerExpressionsOccupyDistinctRegions) {
  const std::filesystem::path session = std::string(FACEMO_LEARN_SESSION) + "-expressions";
  ASSERT_TRUE(std::filesystem::exists(session)) << "made by the learn_session_setup test";
  std::vector<FaceTake> takes;
  for (const auto& f : ListTakeFolders(session)) {
    takes.push_back(ReadFaceTake(f, DefaultExcludedMarkers()));
  }
  ASSERT_EQ(takes.size(), 48u);
  for (const auto& m : takes[0].markers) EXPECT_EQ(m.rfind("LID_", 0), std::string::npos) << m;
  const ExpressionSpace s = LearnExpressionSpace(takes);
  // Measured: 84.5 % kept (the paper: 86.5 %), 95.7 % of held-out frames classified right,
  // Fisher ratio 5.5; every take matched.
  EXPECT_GT(s.pca.explained(), 0.75);
  EXPECT_GT(s.separation.frame_accuracy, 0.9);
  EXPECT_GT(s.separation.fisher_ratio, 3.0);
  EXPECT_TRUE(s.skipped.empty()) << s.skipped.front();
  ASSERT_EQ(s.expressions.size(), 3u);
  for (const auto& [name, curves] : s.expressions) EXPECT_EQ(curves.size(), 12u) << name;
  // The three means are far apart compared to the spread of the frames.
  const auto& m = s.separation.means;
  EXPECT_GT((m.at("happy") - m.at("sad")).norm(), 5.0);
  EXPECT_GT((m.at("happy") - m.at("angry")).norm(), 5.0);
  EXPECT_GT((m.at("angry") - m.at("sad")).norm(), 5.0);
  // Round trip through the file.
  ScratchDir dir;
  s.Write(dir.path() / "e.json");
  const ExpressionSpace r = ExpressionSpace::Read(dir.path() / "e.json");
  EXPECT_EQ(r.markers, s.markers);
  ASSERT_EQ(r.expressions.at("sad").size(), 12u);
  const auto& a = s.expressions.at("sad")[3].coefficients;
  const auto& b = r.expressions.at("sad")[3].coefficients;
  ASSERT_EQ(a.cols(), b.cols());
  for (Eigen::Index f = 0; f < a.cols(); ++f) {
    if (a.col(f).allFinite()) {
      EXPECT_TRUE(a.col(f).isApprox(b.col(f), 1e-12)) << f;
    }
  }
  EXPECT_TRUE(
      r.Displacement(Eigen::Vector3d(1, 2, 3)).isApprox(s.Displacement(Eigen::Vector3d(1, 2, 3))));
}

TEST(KeyVisemes, PerformerShapesShowTheirArticulation) {
  const std::filesystem::path session = FACEMO_LEARN_SESSION;
  std::vector<FaceTake> takes;
  for (const auto& f : ListTakeFolders(session)) takes.push_back(ReadFaceTake(f, {}));
  const KeyVisemes kv = ExtractKeyVisemes(takes, DefaultVisemeTable());
  EXPECT_TRUE(kv.unseen.empty());
  ASSERT_EQ(kv.visemes.size(), 13u);
  // Normalized takes are in the rig's frame of the reference take: z up, the face towards -y.
  auto gap = [&](const std::string& cls) {  // lip aperture: UL above LL
    const auto& m = kv.visemes.at(cls).mean_mm;
    const auto ul = std::find(kv.markers.begin(), kv.markers.end(), "UL") - kv.markers.begin();
    const auto ll = std::find(kv.markers.begin(), kv.markers.end(), "LL") - kv.markers.begin();
    return m(3 * ul + 2) - m(3 * ll + 2);
  };
  auto width = [&](const std::string& cls) {
    const auto& m = kv.visemes.at(cls).mean_mm;
    const auto l = std::find(kv.markers.begin(), kv.markers.end(), "LCL") - kv.markers.begin();
    const auto r = std::find(kv.markers.begin(), kv.markers.end(), "LCR") - kv.markers.begin();
    return (m.segment<3>(3 * l) - m.segment<3>(3 * r)).norm();
  };
  // The performer closes the lips on P B M and opens them on AA; rounding narrows the mouth.
  EXPECT_LT(gap("bilabial") + 2.0, gap("open"));
  EXPECT_LT(gap("bilabial"), gap("spread"));
  EXPECT_LT(width("rounded") + 1.0, width("spread"));
  ScratchDir dir;
  kv.Write(dir.path() / "kv.json");
  const KeyVisemes r = KeyVisemes::Read(dir.path() / "kv.json");
  EXPECT_EQ(r.table.classes, kv.table.classes);
  EXPECT_TRUE(r.ForPhone("M")->mean_mm.isApprox(kv.visemes.at("bilabial").mean_mm));
}

// facemo-learn coart as a call: the model synthesis uses is the one with the lowest
// cross-validated RMSE on the training takes, learned on every marker that moves with speech;
// held-out sentences are predicted by it better than by the paper's model over the training
// phone-middle shapes.
TEST(LearnStage, ChoosesTheModelByCrossValidationAndDrivesEveryMarker) {
  const std::filesystem::path session = FACEMO_LEARN_SESSION;
  ScratchDir dir;
  LearnCoartOptions o;
  o.session = session;
  o.out = dir.path() / "coart";
  o.holdout = 5;
  const LearnCoartSummary s = RunLearnCoart(o, Progress::Silent());
  ASSERT_EQ(s.train.size(), 25u);
  ASSERT_NE(s.file.kind, CoartKind::kDeng2006);
  const std::string best = std::min_element(s.file.selection.begin(), s.file.selection.end(),
                                            [](const auto& a, const auto& b) {
                                              return a.second.score_mm < b.second.score_mm;
                                            })
                               ->first;
  EXPECT_EQ(best.substr(0, best.find('(')), CoartKindName(s.file.kind));
  // The file reads back whole: the learned model drives every marker of the takes.
  const CoartFile back = CoartFile::Read(o.out / "coart.json");
  EXPECT_EQ(back.kind, s.file.kind);
  // Every marker that moves with speech: the 36 but the 9 rigid head markers and the 4 eyelids.
  ASSERT_EQ(back.markers.size(), 23u);
  EXPECT_EQ(std::count(back.markers.begin(), back.markers.end(), "NOSE_TIP"), 0);
  EXPECT_EQ(CoarticulationModel::Read(o.out / "coart.json").diphones.size(),
            s.file.deng2006.diphones.size());  // the paper's part reads as version 1 did
  // Held out: the chosen model against deng2006 over the training key shapes, on the lips.
  std::vector<LipTake> train, held;
  const auto folders = ListTakeFolders(session);
  for (size_t i = 0; i < folders.size(); ++i)
    (i < 25 ? train : held).push_back(ReadLipTake(folders[i], DefaultLipMarkers()));
  const KeyShapes keys = PhoneMiddleKeyShapes(train);
  std::vector<size_t> lips;
  for (const auto& m : DefaultLipMarkers())
    lips.push_back(std::find(back.markers.begin(), back.markers.end(), m) - back.markers.begin());
  // The speaker's closure read back with it: the performer's lip markers 9 mm apart when the lips
  // meet (docs/performer.md), met at every held-out P B M middle by the whole-face model.
  ASSERT_TRUE(back.contacts.has_value());
  EXPECT_EQ(back.contacts->source, "bilabials");
  EXPECT_NEAR(back.contacts->gap_mm, 9.0, 0.6);
  const ContactModel lip_contacts = *back.contacts->OnSensors(DefaultLipMarkers());
  int closed = 0, middles = 0;
  double sq_learned = 0, sq_deng = 0, frames = 0;
  for (const auto& t : held) {
    const std::vector<double> times = FrameTimes(t);
    const Eigen::MatrixXd all = back.SynthesizeLearned(t.phones, times);
    ASSERT_EQ(all.rows(), 3 * 23);
    Eigen::MatrixXd y(3 * lips.size(), all.cols());
    for (size_t k = 0; k < lips.size(); ++k)
      y.middleRows(3 * k, 3) = all.middleRows(3 * lips[k], 3);
    const auto [c, m] = lip_contacts.Closed(t.phones, times, y);
    closed += c, middles += m;
    const SpanError e = SpanSquaredError(t, y);
    const SpanError d =
        SpanSquaredError(t, SynthesizeOverKeyShapes(back.deng2006, t.phones, keys, times));
    sq_learned += e.position_sq, sq_deng += d.position_sq, frames += e.frames;
    EXPECT_EQ(e.frames, d.frames);
  }
  // Measured: the fusion chosen, 0.749 mm against 1.297.
  EXPECT_LT(std::sqrt(sq_learned / frames), 0.85 * std::sqrt(sq_deng / frames));
  EXPECT_GT(middles, 5);
  EXPECT_EQ(closed, middles);
  // A kind given by the user is written as given; no learned block for deng2006.
  o.out = dir.path() / "given";
  o.model = "deng2006";
  EXPECT_EQ(RunLearnCoart(o, Progress::Silent()).file.selection_folds, "given");
  EXPECT_EQ(CoartFile::Read(o.out / "coart.json").kind, CoartKind::kDeng2006);
  o.model = "spline";
  EXPECT_THROW(o.Check(), UsageError);
}

// An EMA recording has four of the ten lip markers: the stage learns from those it has, and the
// learned model drives every sensor (the tongue's too).
TEST(LearnStage, LearnsFromTheLipMarkersAnImportedRecordingHas) {
  FACEMO_REQUIRE_SHARED(normal, "ema/haskins-f01/F01_B01_S01_R01_N.ema.csv");
  FACEMO_REQUIRE_SHARED(fast, "ema/haskins-f01/F01_B01_S01_R01_F.ema.csv");
  ScratchDir dir;
  for (const auto& [src, name] : {std::pair{normal, "n"}, {fast, "f"}}) {
    const auto r = facemo::testing::RunFacemo(
        "import", {src.string(), "-o", (dir.path() / "session" / name).string(), "-q"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  LearnCoartOptions o;
  o.session = dir.path() / "session";
  o.out = dir.path() / "coart";
  const LearnCoartSummary s = RunLearnCoart(o, Progress::Silent());
  EXPECT_EQ(s.file.deng2006.lip_markers, (std::vector<std::string>{"UL", "LL", "LCL", "JAW"}));
  EXPECT_EQ(s.file.selection.count("deng2006"), 1u);
  if (s.file.kind != CoartKind::kDeng2006) {
    EXPECT_EQ(s.file.markers.size(), 7u);  // UL LL LCL JAW and the three tongue sensors
  }
  // Given explicitly, the list is what is used (comma lists are the executable's business).
  o.out = dir.path() / "three";
  o.lip_markers = {"UL", "LL", "JAW"};
  EXPECT_EQ(RunLearnCoart(o, Progress::Silent()).file.deng2006.lip_markers.size(), 3u);
}

TEST(LearnStage, SaysWhatIsMissingWhenGivenTheWrongFolder) {
  const std::filesystem::path session = FACEMO_LEARN_SESSION;
  ScratchDir dir;
  // A take folder where the session is wanted names the folder to give instead.
  LearnCoartOptions c;
  c.session = ListTakeFolders(session).front();
  c.out = dir.path() / "coart";
  const std::string take =
      facemo::testing::ErrorMessage([&] { RunLearnCoart(c, Progress::Silent()); });
  EXPECT_NE(take.find("a take folder"), std::string::npos) << take;
  EXPECT_NE(take.find(session.string()), std::string::npos) << take;
  // A session of neutral takes only: the expression space says so, with the counts.
  LearnExpressionOptions e;
  e.session = session;
  e.out = dir.path() / "expr";
  const std::string neutral =
      facemo::testing::ErrorMessage([&] { RunLearnExpression(e, Progress::Silent()); });
  EXPECT_NE(neutral.find(" 0 expressive"), std::string::npos) << neutral;
}

TEST(LearnTool, WritesModelCardAndPlots) {
  const std::filesystem::path session = FACEMO_LEARN_SESSION;
  ScratchDir dir;
  const auto out = dir.path() / "model";
  auto r = facemo::testing::RunFacemo(
      "learn", {"coart", session.string(), "-o", out.string(), "--holdout", "5", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(out / "coart.json"));
  const std::string card = facemo::testing::ReadFileBytes(out / "coart-card.md");
  EXPECT_NE(card.find("Degree selection"), std::string::npos);
  EXPECT_NE(card.find("learned curves (Algorithm 1)"), std::string::npos);
  if (ProgramAvailable("gnuplot")) {
    EXPECT_TRUE(std::filesystem::exists(out / "plots/coart_degree_cost.png"));
  }
  EXPECT_FALSE(std::filesystem::exists(out.string() + ".partial"));
  r = facemo::testing::RunFacemo("learn", {"coart", session.string(), "-o", out.string()});
  EXPECT_EQ(r.exit_code, 1) << "an existing model is never overwritten";
  // A comma list, as facemo-eval takes its markers.
  r = facemo::testing::RunFacemo(
      "learn", {"coart", session.string(), "-o", (dir.path() / "three").string(), "--lip-markers",
                "UL,LL,JAW", "--model", "deng2006", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CoarticulationModel::Read(dir.path() / "three/coart.json").lip_markers,
            (std::vector<std::string>{"UL", "LL", "JAW"}));
  const auto expr = dir.path() / "expr";
  r = facemo::testing::RunFacemo(
      "learn", {"expr", session.string() + "-expressions", "-o", expr.string(), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(facemo::testing::ReadFileBytes(expr / "expr-card.md").find("Separation"),
            std::string::npos);
  r = facemo::testing::RunFacemo("info", {(expr / "expression-space.json").string()});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("facemo-expression-space"), std::string::npos);
  // The card says by which rule the degree was chosen (as the degree plot's title does).
  EXPECT_TRUE(card.find("least cross-validated weight error") != std::string::npos ||
              card.find("too few to cross-validate") != std::string::npos)
      << card;
  // No output names the .partial folder it was built in, and none has an empty folder.
  for (const auto& folder : {out, dir.path() / "three", expr}) {
    EXPECT_EQ(facemo::testing::FilesMentioning(folder, ".partial"), std::vector<std::string>{})
        << folder;
    EXPECT_EQ(facemo::testing::EmptyFolders(folder), std::vector<std::string>{}) << folder;
  }
}

}  // namespace
}  // namespace facemo::learn
