// synth: patch sampling (determinism, continuity, never stuck), neutral speech from the learned
// models on held-out performer sentences (the lips close on bilabials), and facemo-synth.
#include "synth/synthesis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/c3d.h"
#include "core/error.h"
#include "core/labels.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "core/textgrid.h"
#include "learn/coarticulation.h"
#include "synth/quality.h"
#include "tests/support/testing.h"
#include "tests/synth/learned_models.h"

namespace facemo::synth {
namespace {

using facemo::testing::ReadFileBytes;
using facemo::testing::ScratchDir;

std::vector<Eigen::MatrixXd> Sines(int count) {
  std::vector<Eigen::MatrixXd> out;
  for (int c = 0; c < count; ++c) {
    Eigen::MatrixXd m(3, 200);
    for (int f = 0; f < 200; ++f) {
      const double t = f / 120.0;
      m.col(f) << 5 + std::sin(2 * t + c), 3 * std::cos(1.3 * t + 0.5 * c), 0.5 * std::sin(5 * t);
    }
    out.push_back(m);
  }
  return out;
}

TEST(PatchSample, DeterministicContinuousAndExactLength) {
  const auto in = Sines(4);
  PatchOptions o;
  PatchStats st;
  const Eigen::MatrixXd a = PatchSample(in, 1000, o, &st);
  EXPECT_EQ(a.cols(), 1000);
  EXPECT_TRUE(a.allFinite());
  EXPECT_TRUE(a.isApprox(PatchSample(in, 1000, o)));  // same seed, same curve
  o.seed = 2;
  EXPECT_FALSE(a.isApprox(PatchSample(in, 1000, o)));
  // The inputs move at most ~0.06 per sample; a seam must not jump much more.
  double max_step = 0;
  for (int f = 1; f < 1000; ++f) max_step = std::max(max_step, (a.col(f) - a.col(f - 1)).norm());
  EXPECT_LT(max_step, 0.5);
  EXPECT_GT(st.patches, 30);
}

TEST(PatchSample, RelaxesInsteadOfGettingStuck) {
  // Two constant curves far apart: after a patch of one, no patch of the other qualifies at the
  // tolerance, and one of the same curve always does; with jumps only between them it relaxes.
  std::vector<Eigen::MatrixXd> in = {Eigen::MatrixXd::Constant(3, 40, 0.0),
                                     Eigen::MatrixXd::Constant(3, 40, 10.0)};
  in[0].col(39).setConstant(1.0);  // every patch ends away from every start of its own curve
  in[1].col(39).setConstant(11.0);
  PatchOptions o;
  o.patch = 40;
  PatchStats st;
  const Eigen::MatrixXd a = PatchSample(in, 400, o, &st);
  EXPECT_EQ(a.cols(), 400);
  EXPECT_TRUE(a.allFinite());
  EXPECT_GT(st.relaxations, 0);
  EXPECT_THROW(PatchSample({Eigen::MatrixXd::Constant(3, 10, 1.0)}, 50, PatchOptions{}), Error);
}

// New signals, not copies: no stretch of the output longer than a patch equals a stretch of an
// input; every sample inside the inputs' range (cross-fades stay between their ends).
TEST(PatchSample, OutputIsNewYetWithinTheTrainingRange) {
  const auto in = Sines(4);
  PatchOptions o;
  const Eigen::MatrixXd a = PatchSample(in, 3000, o);
  Eigen::VectorXd lo = in[0].rowwise().minCoeff(), hi = in[0].rowwise().maxCoeff();
  for (const auto& c : in) {
    lo = lo.cwiseMin(c.rowwise().minCoeff());
    hi = hi.cwiseMax(c.rowwise().maxCoeff());
  }
  for (Eigen::Index f = 0; f < a.cols(); ++f) {
    EXPECT_TRUE((a.col(f).array() >= lo.array() - 1e-12).all() &&
                (a.col(f).array() <= hi.array() + 1e-12).all())
        << f;
  }
  // Longest run of output samples equal, one for one, to consecutive samples of one input.
  Eigen::Index longest = 0;
  for (const auto& c : in) {
    for (Eigen::Index shift = -c.cols(); shift < a.cols(); ++shift) {
      Eigen::Index run = 0;
      for (Eigen::Index f = std::max<Eigen::Index>(0, shift); f < a.cols() && f - shift < c.cols();
           ++f) {
        run = (a.col(f) - c.col(f - shift)).norm() < 1e-12 ? run + 1 : 0;
        longest = std::max(longest, run);
      }
    }
  }
  EXPECT_LE(longest, o.patch);
  EXPECT_GE(longest, o.patch - o.boundary);  // the patches themselves are copied
}

struct Models {
  learn::CoarticulationModel coart;
  learn::KeyVisemes visemes;
  std::vector<learn::FaceTake> held_out;
};

const Models& LearnedModels() {
  static const Models m = [] {
    Models out;
    std::vector<learn::LipTake> lips;
    std::vector<learn::FaceTake> faces;
    const auto takes = ListTakeFolders(FACEMO_LEARN_SESSION);
    for (size_t i = 0; i < takes.size(); ++i) {
      if (i < 25) {
        lips.push_back(learn::ReadLipTake(takes[i], learn::DefaultLipMarkers()));
        faces.push_back(learn::ReadFaceTake(takes[i], {}));
      } else {
        out.held_out.push_back(learn::ReadFaceTake(takes[i], {}));
      }
    }
    out.coart = learn::LearnCoarticulation(lips, learn::CoartOptions{});
    out.visemes = learn::ExtractKeyVisemes(faces, DefaultVisemeTable());
    return out;
  }();
  return m;
}

TEST(Speech, HeldOutSentencesCloseTheLipsOnBilabials) {
  const Models& m = LearnedModels();
  ASSERT_EQ(m.held_out.size(), 5u);
  const auto& labels = m.visemes.markers;
  const int ul = static_cast<int>(std::find(labels.begin(), labels.end(), "UL") - labels.begin());
  const int ll = static_cast<int>(std::find(labels.begin(), labels.end(), "LL") - labels.begin());
  double closed = 0, open = 0;
  int n_closed = 0, n_open = 0;
  double sq = 0;
  int64_t samples = 0;
  for (const auto& t : m.held_out) {
    const int64_t frames = t.frames.cols();
    const SpeechResult r = SynthesizeSpeech(m.coart, m.visemes, t.phones, t.rate_hz, frames);
    ASSERT_TRUE(r.markers_mm.allFinite());
    for (const auto& p : t.phones) {
      const int64_t f = std::llround((p.start_s + p.end_s) / 2 * t.rate_hz);
      if (f >= frames) continue;
      const double gap =
          (r.markers_mm.block<3, 1>(3 * ul, f) - r.markers_mm.block<3, 1>(3 * ll, f)).norm();
      if (p.label == "P" || p.label == "B" || p.label == "M") closed += gap, ++n_closed;
      if (p.label == "AA" || p.label == "AE" || p.label == "AW") open += gap, ++n_open;
    }
    // The synthesised face stays near the recorded one (same speaker, same sentence's phones).
    for (int64_t f = 0; f < frames; ++f) {
      if (!t.valid[static_cast<size_t>(f)]) continue;
      sq += (r.markers_mm.col(f) - t.frames.col(f)).squaredNorm();
      samples += static_cast<int64_t>(labels.size());
    }
  }
  ASSERT_GT(n_closed, 3);
  ASSERT_GT(n_open, 3);
  EXPECT_LT(closed / n_closed + 3.0, open / n_open);
  const double rmse = std::sqrt(sq / samples);
  EXPECT_LT(rmse, 3.0) << "RMSE per marker over the whole face, mm";
}

// Against the baselines on the same key shapes and timing: the key shape of each phone at its
// middle, joined linearly or by a raised cosine. The learned co-articulation must be closer to the
// recorded lips of the held-out sentences than both.
TEST(Speech, HeldOutSentencesBeatLinearAndCosineInterpolation) {
  const Models& m = LearnedModels();
  const auto& labels = m.visemes.markers;
  std::vector<Eigen::Index> lips;
  for (const auto& l : learn::DefaultLipMarkers())
    lips.push_back(std::find(labels.begin(), labels.end(), l) - labels.begin());
  double sq_learned = 0, sq_linear = 0, sq_cosine = 0;
  int64_t n = 0;
  for (const auto& t : m.held_out) {
    const int64_t frames = t.frames.cols();
    const SpeechResult r = SynthesizeSpeech(m.coart, m.visemes, t.phones, t.rate_hz, frames);
    std::vector<double> mid;
    std::vector<Eigen::VectorXd> key;
    for (const auto& p : t.phones) {
      const auto* k = m.visemes.ForPhone(p.label);
      if (k == nullptr) k = m.visemes.ForPhone("sil");
      mid.push_back((p.start_s + p.end_s) / 2);
      key.push_back(k->mean_mm);
    }
    for (int64_t f = 0; f < frames; ++f) {
      const double time = f / t.rate_hz;
      if (!t.valid[static_cast<size_t>(f)] || time < mid.front() || time > mid.back()) continue;
      const size_t i =
          static_cast<size_t>(std::upper_bound(mid.begin(), mid.end(), time) - mid.begin() - 1);
      const size_t j = std::min(i + 1, mid.size() - 1);
      const double u = j == i ? 0.0 : (time - mid[i]) / (mid[j] - mid[i]);
      const double c = 0.5 - 0.5 * std::cos(M_PI * u);
      for (Eigen::Index l : lips) {
        const Eigen::Vector3d truth = t.frames.block<3, 1>(3 * l, f);
        const Eigen::Vector3d lin =
            (1 - u) * key[i].segment<3>(3 * l) + u * key[j].segment<3>(3 * l);
        const Eigen::Vector3d cos =
            (1 - c) * key[i].segment<3>(3 * l) + c * key[j].segment<3>(3 * l);
        sq_learned += (r.markers_mm.block<3, 1>(3 * l, f) - truth).squaredNorm();
        sq_linear += (lin - truth).squaredNorm();
        sq_cosine += (cos - truth).squaredNorm();
        ++n;
      }
    }
  }
  const double learned = std::sqrt(sq_learned / n), linear = std::sqrt(sq_linear / n),
               cosine = std::sqrt(sq_cosine / n);
  std::printf("held-out lip RMSE per marker: learned %.3f mm, linear %.3f mm, cosine %.3f mm\n",
              learned, linear, cosine);
  EXPECT_LT(learned, linear);
  EXPECT_LT(learned, cosine);
}

// Blendshape weights: an RBF fitted on performer frames whose "artist" weights are known functions
// of the lip opening and the mouth width must reproduce them on synthesised motion.
TEST(Speech, BlendshapeWeightsFollowTheLips) {
  const Models& m = LearnedModels();
  const auto& labels = m.visemes.markers;
  auto index = [&](const char* l) {
    return static_cast<Eigen::Index>(std::find(labels.begin(), labels.end(), l) - labels.begin());
  };
  const Eigen::Index ul = index("UL"), ll = index("LL"), lcl = index("LCL"), lcr = index("LCR");
  auto opening = [&](const Eigen::VectorXd& x) {
    return (x.segment<3>(3 * ul) - x.segment<3>(3 * ll)).norm();
  };
  auto width = [&](const Eigen::VectorXd& x) {
    return (x.segment<3>(3 * lcl) - x.segment<3>(3 * lcr)).norm();
  };
  // Pairs: the phone middles of the held-out takes' first three sentences.
  std::vector<Eigen::VectorXd> frames;
  for (size_t t = 0; t < 3; ++t) {
    const auto& take = m.held_out[t];
    for (const auto& p : take.phones) {
      const int64_t f = std::llround((p.start_s + p.end_s) / 2 * take.rate_hz);
      if (f < take.frames.cols() && take.valid[static_cast<size_t>(f)]) {
        frames.push_back(take.frames.col(f));
      }
    }
  }
  ASSERT_GT(frames.size(), 40u);
  double omin = 1e9, omax = -1e9, wmin = 1e9, wmax = -1e9;
  for (const auto& x : frames) {
    omin = std::min(omin, opening(x)), omax = std::max(omax, opening(x));
    wmin = std::min(wmin, width(x)), wmax = std::max(wmax, width(x));
  }
  auto artist = [&](const Eigen::VectorXd& x) {
    return Eigen::Vector2d(std::clamp((opening(x) - omin) / (omax - omin), 0.0, 1.0),
                           std::clamp((width(x) - wmin) / (wmax - wmin), 0.0, 1.0));
  };
  learn::RbfModel rbf;
  // Inputs: the lip markers through the co-articulation model's PCA.
  rbf.markers = m.coart.lip_markers.empty() ? learn::DefaultLipMarkers() : m.coart.lip_markers;
  rbf.pca_mean = m.coart.pca.mean;
  rbf.pca_components = m.coart.pca.components;
  auto lips = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd v(static_cast<Eigen::Index>(3 * rbf.markers.size()));
    for (size_t k = 0; k < rbf.markers.size(); ++k) {
      v.segment<3>(static_cast<Eigen::Index>(3 * k)) =
          x.segment<3>(3 * index(rbf.markers[k].c_str()));
    }
    return v;
  };
  Eigen::MatrixXd in(rbf.pca_components.cols(), static_cast<Eigen::Index>(frames.size()));
  Eigen::MatrixXd outw(static_cast<Eigen::Index>(frames.size()), 2);
  for (size_t i = 0; i < frames.size(); ++i) {
    in.col(static_cast<Eigen::Index>(i)) =
        rbf.pca_components.transpose() * (lips(frames[i]) - rbf.pca_mean);
    outw.row(static_cast<Eigen::Index>(i)) = artist(frames[i]).transpose();
  }
  learn::RbfModel fitted = learn::FitRbf(in, outw);
  fitted.markers = rbf.markers;
  fitted.pca_mean = rbf.pca_mean;
  fitted.pca_components = rbf.pca_components;
  fitted.blendshapes = {"jawOpen", "mouthWide"};
  // Synthesised motion of the other two held-out sentences.
  for (size_t t = 3; t < 5; ++t) {
    const auto& take = m.held_out[t];
    const auto r =
        SynthesizeSpeech(m.coart, m.visemes, take.phones, take.rate_hz, take.frames.cols());
    const Eigen::MatrixXd w = BlendshapeWeights(fitted, labels, r.markers_mm);
    EXPECT_GE(w.minCoeff(), 0.0);
    EXPECT_LE(w.maxCoeff(), 1.0);
    // Correlation of predicted jawOpen with the artist's rule applied to the synthesised markers.
    Eigen::VectorXd a(w.cols()), b(w.cols());
    for (Eigen::Index f = 0; f < w.cols(); ++f) {
      a(f) = w(0, f);
      b(f) = artist(r.markers_mm.col(f))(0);
    }
    const Eigen::VectorXd ac = a.array() - a.mean(), bc = b.array() - b.mean();
    EXPECT_GT(ac.dot(bc) / (ac.norm() * bc.norm()), 0.9) << take.name;
  }
  std::vector<std::string> no_lips = labels;
  no_lips[static_cast<size_t>(ul)] = "X";
  EXPECT_THROW(BlendshapeWeights(fitted, no_lips, Eigen::MatrixXd::Zero(3 * 36, 2)), Error);
}

// The warnings fire on what they name and stay quiet on a plausible face: a mouth whose
// antagonists cancel, a lopsided pair, and the face-fit limits each crossed once.
TEST(Quality, WarnsOnCancellingAndLopsidedWeightsAndOnALooseFit) {
  const std::vector<std::string> names = {"jawOpen", "jawLeft", "jawRight", "mouthSmileLeft",
                                          "mouthSmileRight"};
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(5, 100);
  for (int f = 0; f < 100; ++f) {
    w(0, f) = 0.5 + 0.5 * std::sin(f / 10.0);  // the jaw opens and closes
    w(3, f) = w(4, f) = 0.3;                   // a symmetric smile
  }
  EXPECT_TRUE(CheckWeights(names, w, 100).empty());
  EXPECT_EQ(AntagonisticPairs(names).size(), 1u);
  EXPECT_EQ(MirroredPairs(names).size(), 2u);  // jawLeft/Right and the smile
  w.block(1, 40, 2, 10).setConstant(0.9);      // jawLeft and jawRight together for 0.1 s
  w.block(3, 70, 1, 5).setConstant(0.95);      // one corner only for 50 ms
  const auto warned = CheckWeights(names, w, 100);
  ASSERT_EQ(warned.size(), 2u);
  EXPECT_EQ(warned[0].code, "antagonistic");
  EXPECT_NE(warned[0].message.find("10 of 100 frames"), std::string::npos) << warned[0].message;
  EXPECT_EQ(warned[1].code, "lopsided");
  EXPECT_NE(warned[1].message.find("mouthSmileLeft 0.95"), std::string::npos) << warned[1].message;
  const FaceFitQuality demo_head{true, 36, 4.97, 0.54};  // brunette-t in the demo
  EXPECT_TRUE(CheckFaceFit(demo_head).empty());
  const FaceFitQuality ema{true, 4, 17.46, 0.3};  // a Haskins take onto brunette-t
  const auto loose = CheckFaceFit(ema);
  ASSERT_EQ(loose.size(), 2u);
  EXPECT_EQ(loose[0].code, "few-markers");
  EXPECT_EQ(loose[1].code, "rest-alignment");
  EXPECT_EQ(CheckFaceFit({true, 36, 1.0, 2.0}).at(0).code, "fit-residual");
  EXPECT_TRUE(CheckFaceFit({}).empty());  // the RBF mapping has no fit to judge
  EXPECT_EQ(CheckFaceFit({true, 36, 1.0, 0.2, {"jawOpen"}}).at(0).code, "still-targets");
  // What an animator sees: a shape speech does not use carrying the mouth, a pinned target, a
  // jaw that does not follow the lips, an expression whose signature stays low.
  const std::vector<std::string> more = {"jawOpen", "jawForward", "mouthSmileLeft",
                                         "mouthSmileRight", "Fcl_ALL_Neutral"};
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(5, 100);
  for (int f = 0; f < 100; ++f) {
    m(0, f) = 0.2 + 0.2 * std::sin(f / 10.0);
    m(1, f) = 0.5;  // jawForward above jawOpen throughout
    m(4, f) = 1.0;  // held at its end
  }
  std::vector<std::string> codes;
  for (const auto& q : CheckWeights(more, m, 100)) codes.push_back(q.code);
  EXPECT_EQ(codes, (std::vector<std::string>{"foreign-shape", "pinned"}));
  EXPECT_EQ(CheckJawFollowsLips(0.1).at(0).code, "jaw-lips");
  EXPECT_TRUE(CheckJawFollowsLips(0.9).empty());
  EXPECT_TRUE(CheckJawFollowsLips(std::nan("")).empty());  // no lips to follow
  EXPECT_EQ(CheckExpression("happy", more, m).at(0).code, "expression-signature");
  EXPECT_TRUE(CheckExpression("neutral", more, m).empty());
  m.row(2).setConstant(0.6);
  m.row(3).setConstant(0.6);
  EXPECT_TRUE(CheckExpression("happy", more, m).empty());
  EXPECT_TRUE(CheckExpression("angry", more, m).empty());  // no browDown on this head: no check
}

TEST(SynthTool, WritesMarkersCurvesAndReport) {
  ScratchDir dir;
  const auto session = std::string(FACEMO_LEARN_SESSION);
  ASSERT_EQ(facemo::testing::LearnCoartAndVisemes(session, dir.path()), "");
  auto r = facemo::testing::RunFacemo(
      "learn", {"expr", session + "-expressions", "-o", (dir.path() / "expr").string(), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto take = ListTakeFolders(session).back();
  const auto out = dir.path() / "out";
  const std::vector<std::string> common = {
      "--phones",  (take / "phones.lab").string(),
      "--coart",   (dir.path() / "coart/coart.json").string(),
      "--visemes", (dir.path() / "visemes/key-visemes.json").string(),
      "-q"};
  auto args = common;
  const std::vector<std::string> more = {"--expression-space",
                                         (dir.path() / "expr/expression-space.json").string(),
                                         "--expression",
                                         "sad",
                                         "-o",
                                         out.string()};
  args.insert(args.end(), more.begin(), more.end());
  // An RBF model on the lip markers (weights: the first PCA coefficient, squashed to 0..1).
  const Models& models = LearnedModels();
  {
    const auto& pca = models.coart.pca;
    Eigen::MatrixXd in(pca.components.cols(), 30), w(30, 1);
    for (int i = 0; i < 30; ++i) {
      in.col(i) = Eigen::VectorXd::Constant(pca.components.cols(), 0.0);
      in(0, i) = -6 + 0.4 * i;
      w(i, 0) = 1 / (1 + std::exp(-in(0, i)));
    }
    learn::RbfModel rbf = learn::FitRbf(in, w);
    rbf.markers = learn::DefaultLipMarkers();
    rbf.pca_mean = pca.mean;
    rbf.pca_components = pca.components;
    rbf.blendshapes = {"jawOpen"};
    rbf.Write(dir.path() / "rbf.json");
  }
  args.insert(args.end() - 2, {"--rbf", (dir.path() / "rbf.json").string()});
  r = facemo::testing::RunFacemo("synth", args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const C3dFile c3d = ReadC3d(out / "synth.c3d");
  {
    std::istringstream weights(facemo::testing::ReadFileBytes(out / "weights.csv"));
    std::string line;
    std::getline(weights, line);
    EXPECT_EQ(line, "time_s,jawOpen");
    int64_t rows = 0;
    while (std::getline(weights, line)) {
      const double v = std::stod(line.substr(line.find(',') + 1));
      EXPECT_GE(v, 0.0);
      EXPECT_LE(v, 1.0);
      ++rows;
    }
    EXPECT_EQ(rows, c3d.points.frame_count);
  }
  EXPECT_EQ(c3d.points.marker_count(), 36);
  EXPECT_NEAR(c3d.points.rate_hz, 120.0, 1e-9);
  EXPECT_EQ(c3d.points.GapFraction(), 0.0);
  EXPECT_NE(facemo::testing::ReadFileBytes(out / "report.md").find("Expression sad"),
            std::string::npos);
  EXPECT_NE(facemo::testing::ReadFileBytes(out / "curves.csv").find("piees_1"), std::string::npos);
  // Nothing overwritten; an unknown expression names the ones there are.
  r = facemo::testing::RunFacemo("synth", args);
  EXPECT_EQ(r.exit_code, 1);
  args.back() = (dir.path() / "out2").string();
  *(std::find(args.begin(), args.end(), "--expression") + 1) = "bored";
  r = facemo::testing::RunFacemo("synth", args);
  EXPECT_EQ(r.exit_code, 1);  // the name is not in the file: a data error, no usage trailer
  EXPECT_NE(r.err.find("happy"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("--help"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out2")) << "refused before any work";
  // A face that is not glTF is called what it is; the JSON library's words are never shown.
  *(std::find(args.begin(), args.end(), "--expression") + 1) = "sad";
  args.insert(args.end() - 2, {"--face", (out / "synth.c3d").string()});
  r = facemo::testing::RunFacemo("synth", args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("synth.c3d: expected a glTF 2.0 face"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out2")) << "refused before any work";
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out2"));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out2.partial"));
  // Intensity 0 is the neutral speech exactly.
  {
    auto base = common;
    base.insert(base.end(), {"--no-preview", "-o", (dir.path() / "neutral").string()});
    ASSERT_EQ(facemo::testing::RunFacemo("synth", base).exit_code, 0);
    auto zero = common;
    zero.insert(zero.end(), {"--no-preview", "--expression-space",
                             (dir.path() / "expr/expression-space.json").string(), "--expression",
                             "happy", "--intensity", "0", "-o", (dir.path() / "zero").string()});
    ASSERT_EQ(facemo::testing::RunFacemo("synth", zero).exit_code, 0);
    const C3dFile a = ReadC3d(dir.path() / "neutral/synth.c3d"),
                  b = ReadC3d(dir.path() / "zero/synth.c3d");
    EXPECT_EQ(a.points.positions_mm, b.points.positions_mm);
  }
  // The default face animated, and a preview of the same length as the speech.
  EXPECT_TRUE(std::filesystem::exists(out / "face.glb"));
  const auto probe =
      RunProcess({"ffprobe", "-v", "error", "-show_entries", "stream=codec_name:format=duration",
                  "-of", "csv=p=0", (out / "preview.mp4").string()});
  ASSERT_EQ(probe.exit_code, 0) << probe.err;
  EXPECT_NE(probe.out.find("h264"), std::string::npos) << probe.out;
  const double seconds =
      std::stod(probe.out.substr(probe.out.rfind('\n', probe.out.size() - 2) + 1));
  EXPECT_NEAR(seconds, (c3d.points.frame_count - 1) / 120.0, 0.1) << probe.out;
}

// Text with its speech (aligned on the fly) and text alone (timed by the learned durations).
TEST(SynthTool, FromTextWithAndWithoutAudio) {
  ScratchDir dir;
  const auto session = std::string(FACEMO_LEARN_SESSION);
  ASSERT_EQ(facemo::testing::LearnCoartAndVisemes(session, dir.path()), "");
  const auto take = ListTakeFolders(session).back();
  const Take folder = ReadTakeFolder(take);
  const std::vector<std::string> models = {
      "--coart", (dir.path() / "coart/coart.json").string(), "--visemes",
      (dir.path() / "visemes/key-visemes.json").string(), "-q"};
  auto with = [&](std::vector<std::string> a) {
    a.insert(a.end(), models.begin(), models.end());
    return facemo::testing::RunFacemo("synth", a);
  };
  auto r = with({"--text", folder.manifest.sentence, "--audio", (take / "take.wav").string(), "-o",
                 (dir.path() / "aligned").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const TextGrid g = ReadTextGrid(dir.path() / "aligned/phones.TextGrid");
  const auto truth = ReadLabelFile(take / "phones.lab");
  EXPECT_NEAR(g.Find("phones")->items.back().end_s, truth.back().end_s, 0.05);
  EXPECT_GT(ReadFileBytes(dir.path() / "aligned/preview.mp4").size(), 1000u);
  // No output names the .partial folder it was built in (facemo-align ran inside it), and no
  // folder is left empty.
  EXPECT_EQ(facemo::testing::FilesMentioning(dir.path() / "aligned", ".partial"),
            std::vector<std::string>{});
  EXPECT_EQ(facemo::testing::EmptyFolders(dir.path() / "aligned"), std::vector<std::string>{});
  // Text alone: as many phones as the sentence has, lasting about as long as it was spoken.
  r = with(
      {"--text", folder.manifest.sentence, "--no-preview", "-o", (dir.path() / "text").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const C3dFile c3d = ReadC3d(dir.path() / "text/synth.c3d");
  const double spoken = truth.back().end_s;
  EXPECT_NEAR((c3d.points.frame_count - 1) / 120.0, spoken, 0.35 * spoken);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "text/preview.mp4"));
  EXPECT_NE(ReadFileBytes(dir.path() / "text/report.md").find("mean durations"), std::string::npos);
  {
    // The jaw opens the mouth: jawOpen rises and falls with the lips' opening.
    const std::string report = ReadFileBytes(dir.path() / "text/report.md");
    const std::string key = "jawOpen follows the lips' opening (UL to LL) with r = ";
    const size_t at = report.find(key);
    ASSERT_NE(at, std::string::npos) << report;
    EXPECT_GT(std::stod(report.substr(at + key.size(), 6)), 0.7) << report;
    // Every P B M of the sentence closed on the markers (the speaker's closure, learned).
    const size_t lips = report.find("Lips: ");
    ASSERT_NE(lips, std::string::npos) << report;
    int closed = -1, middles = -1;
    ASSERT_EQ(std::sscanf(report.c_str() + lips, "Lips: %d of %d", &closed, &middles), 2);
    EXPECT_GT(middles, 0);
    EXPECT_EQ(closed, middles) << report.substr(lips, 200);
    // ... and on the default face's lips (its inner edges), held there by the solve.
    const size_t head = report.find("Lips on the head: ");
    ASSERT_NE(head, std::string::npos) << report;
    int sealed = -1, bilabials = -1;
    ASSERT_EQ(std::sscanf(report.c_str() + head, "Lips on the head: %d of %d", &sealed, &bilabials),
              2);
    EXPECT_EQ(bilabials, middles);
    EXPECT_EQ(sealed, bilabials) << report.substr(head, 300);
  }
  // Neither phones nor text.
  r = with({"-o", (dir.path() / "none").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--text"), std::string::npos) << r.err;
  // An empty text is a usage error, said as such; digits are the aligner's refusal, passed on
  // with facemo-align's exit code 1 and without its help trailer.
  r = with({"--text", "", "-o", (dir.path() / "none").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--text: expected words, found an empty text"), std::string::npos) << r.err;
  r = with({"--text", "room 101", "--audio", (take / "take.wav").string(), "-o",
            (dir.path() / "none").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("found a digit"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("--help"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "none"));
  // Labels the visemes do not know: a warning on stderr and in the report; --strict exits 1 and
  // keeps the output.
  {
    std::ofstream(dir.path() / "odd.lab") << "0 0.2 sil\n0.2 0.35 hh\n0.35 0.5 qq\n0.5 0.7 ow\n"
                                             "0.7 0.9 sil\n";
  }
  const std::vector<std::string> odd = {"--phones", (dir.path() / "odd.lab").string(),
                                        "--no-preview", "-o"};
  auto odd_run = [&](const std::string& out, bool strict) {
    std::vector<std::string> a = odd;
    a.push_back((dir.path() / out).string());
    if (strict) a.push_back("--strict");
    return with(a);
  };
  r = odd_run("odd", false);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: no key viseme for the phone labels qq"), std::string::npos)
      << r.err;
  EXPECT_NE(ReadFileBytes(dir.path() / "odd/report.md").find("**phones-fell-back**"),
            std::string::npos);
  r = odd_run("odd-strict", true);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("--strict and quality warnings"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "odd-strict/report.md"));
}

}  // namespace
}  // namespace facemo::synth
