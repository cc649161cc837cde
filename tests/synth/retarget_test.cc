// Retargeting across identities: a performance with known ARKit weights made by one head's
// markers, solved onto another person's head (brunette-t and rpm-avatar-2 share a topology, so
// the same weights are the truth on both), by each way of carrying the motion between them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "core/c3d.h"
#include "core/face_model.h"
#include "core/take.h"
#include "fixtures/performer/arkit_performance.h"
#include "fixtures/performer/face.h"
#include "fixtures/performer/layout.h"
#include "fixtures/performer/rom.h"
#include "learn/rom.h"
#include "synth/face_fit.h"
#include "synth/lip_seal.h"
#include "synth/obj_head.h"
#include "synth/quality.h"
#include "synth/retarget_recovery.h"
#include "synth/viewer.h"
#include "tests/support/testing.h"

namespace facemo::synth {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = FACEMO_SOURCE_DIR;

// ---- The performer's recorded takes (fixtures/session, with their truth) onto real heads.

// A take of the bundled session in the performer's head frame: the clean markers brought back
// through the true head poses, 0.25 mm of noise added (the rig's level), and the truth channels.
struct TruthTake {
  std::vector<TimedLabel> phones;  // truth/phones.lab
  std::vector<std::string> labels;
  Eigen::MatrixXd markers;                         // (3 x markers) x frames, mm
  std::map<std::string, Eigen::VectorXd> channel;  // truth column -> per frame
};

using facemo::testing::ReadCsvNumbers;

TruthTake ReadTruthTake(const fs::path& take, uint64_t seed) {
  TruthTake t;
  t.phones = ReadLabelFile(take / "truth/phones.lab");
  const C3dFile c3d = ReadC3d(take / "truth/clean.c3d");
  const MarkerTrajectories& m = c3d.points;
  t.labels = m.labels;
  std::vector<std::string> h;
  const auto poses = ReadCsvNumbers(take / "truth/head_poses.csv", &h);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.25);
  t.markers.resize(3 * m.marker_count(), m.frame_count);
  for (int64_t f = 0; f < m.frame_count; ++f) {
    const auto& p = poses[static_cast<size_t>(f)];
    Eigen::Isometry3d world_from_head = Eigen::Isometry3d::Identity();
    world_from_head.linear() = Eigen::Quaterniond(p[1], p[2], p[3], p[4]).toRotationMatrix();
    world_from_head.translation() = Eigen::Vector3d(p[5], p[6], p[7]);
    for (int k = 0; k < m.marker_count(); ++k) {
      const Eigen::Vector3d q = world_from_head.inverse() * m.position(f, k).cast<double>();
      for (int a = 0; a < 3; ++a) t.markers(3 * k + a, f) = q(a) + noise(rng);
    }
  }
  for (const char* file : {"truth/articulators.csv", "truth/expression.csv"}) {
    std::vector<std::string> header;
    const auto rows = ReadCsvNumbers(take / file, &header);
    for (size_t c = 2; c < header.size(); ++c) {
      Eigen::VectorXd v(static_cast<Eigen::Index>(rows.size()));
      for (size_t f = 0; f < rows.size(); ++f) v(static_cast<Eigen::Index>(f)) = rows[f][c];
      t.channel[header[c]] = v;
    }
  }
  return t;
}

// The performer's ROM, acted and recorded with the rig's noise, in the head frame (as
// facemo-normalize leaves it), and the calibration learned from it.
learn::Calibration PerformerCalibration(uint64_t seed) {
  const fixtures::RomPerformance rom = fixtures::PerformRom(120.0, seed);
  MarkerTrajectories m;
  for (const auto& spec : fixtures::MarkerLayout()) m.labels.push_back(spec.label);
  m.rate_hz = 120.0;
  m.Resize(rom.articulators.rows());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.25);
  for (int64_t f = 0; f < m.frame_count; ++f) {
    const Eigen::MatrixX3d p =
        fixtures::FaceInHead(rom.articulators.row(f), rom.expression.row(f), rom.blinks(f));
    for (int k = 0; k < m.marker_count(); ++k) {
      Eigen::Vector3f q;
      for (int a = 0; a < 3; ++a) q(a) = static_cast<float>(p(k, a) + noise(rng));
      m.set_position(f, k, q);
      m.flags[m.sample_index(f, k)] = 0;
    }
  }
  return learn::LearnCalibration(m, rom.poses, learn::DefaultRomPoses(), "performer ROM");
}

// Each truth channel and the ARKit shapes that name it (their mean).
const std::vector<std::pair<std::string, std::vector<std::string>>>& ChannelShapes() {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> c = {
      {"corner_up", {"mouthSmileLeft", "mouthSmileRight"}},
      {"corner_down", {"mouthFrownLeft", "mouthFrownRight"}},
      {"brow_inner_raise", {"browInnerUp"}},
      {"brow_outer_raise", {"browOuterUpLeft", "browOuterUpRight"}},
      {"brow_lower", {"browDownLeft", "browDownRight"}},
      {"cheek_raise", {"cheekSquintLeft", "cheekSquintRight"}},
      {"lid_narrow", {"eyeSquintLeft", "eyeSquintRight"}},
      {"lip_press", {"mouthPressLeft", "mouthPressRight"}},
      {"blink", {"eyeBlinkLeft", "eyeBlinkRight"}},
      {"jaw_mm", {"jawOpen"}},
      {"protrusion_mm", {"mouthPucker", "mouthFunnel"}},
  };
  return c;
}

// Shapes the performer's face never makes.
const std::vector<std::string>& NeverMade() {
  static const std::vector<std::string> n = {"jawForward", "mouthDimpleLeft", "mouthDimpleRight",
                                             "cheekPuff",  "mouthShrugUpper", "mouthShrugLower",
                                             "tongueOut"};
  return n;
}

struct Fidelity {
  std::map<std::string, double> r;          // channel -> Pearson r
  std::set<std::string> warnings;           // the quality warnings' codes over the takes
  std::map<std::string, double> never_p99;  // shape -> 99th percentile
  double happy_smile_mean = 0;
};

double Percentile(Eigen::VectorXd v, double q) {
  std::sort(v.data(), v.data() + v.size());
  return v(static_cast<Eigen::Index>(q * static_cast<double>(v.size() - 1)));
}

// Every take of the session solved by `solve` (markers -> weights, fit targets), pooled.
template <typename Solve>
Fidelity MeasureFidelity(Solve solve) {
  Fidelity out;
  std::map<std::string, std::vector<double>> truth, shape;
  std::vector<double> smile_happy;
  uint64_t seed = 100;
  for (const auto& take : ListTakeFolders(kSource / "fixtures/session")) {
    if (take.filename().string().rfind("s026_", 0) != 0) continue;  // one sentence, 4 expressions
    const TruthTake t = ReadTruthTake(take, ++seed);
    std::vector<std::string> targets;
    const Eigen::MatrixXd w = solve(t, &targets);
    const std::string expression = take.filename().string().substr(5);
    for (const auto& q : CheckWeights(targets, w, 120.0)) out.warnings.insert(q.code);
    for (const auto& q : CheckExpression(expression, targets, w))
      out.warnings.insert(expression + " " + q.code);
    auto row = [&](const std::string& name) -> Eigen::VectorXd {
      const auto it = std::find(targets.begin(), targets.end(), name);
      return it == targets.end() ? Eigen::VectorXd::Zero(w.cols())
                                 : Eigen::VectorXd(w.row(it - targets.begin()).transpose());
    };
    for (const auto& [channel, names] : ChannelShapes()) {
      Eigen::VectorXd s = Eigen::VectorXd::Zero(w.cols());
      for (const auto& n : names) s += row(n) / static_cast<double>(names.size());
      for (Eigen::Index f = 0; f < w.cols(); ++f) {
        truth[channel].push_back(t.channel.at(channel)(f));
        shape[channel].push_back(s(f));
      }
    }
    for (const auto& n : NeverMade()) {
      const Eigen::VectorXd v = row(n);
      for (Eigen::Index f = 0; f < v.size(); ++f) shape["never " + n].push_back(v(f));
    }
    if (take.filename().string().find("happy") != std::string::npos) {
      const Eigen::VectorXd s = (row("mouthSmileLeft") + row("mouthSmileRight")) / 2;
      const Eigen::VectorXd& cu = t.channel.at("corner_up");
      for (Eigen::Index f = 0; f < s.size(); ++f)
        if (cu(f) >= 0.7) smile_happy.push_back(s(f));  // the expression at full intensity
    }
  }
  auto vec = [](const std::vector<double>& v) {
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  };
  for (const auto& [channel, names] : ChannelShapes())
    out.r[channel] = Correlation(vec(truth[channel]), vec(shape[channel]));
  for (const auto& n : NeverMade()) out.never_p99[n] = Percentile(vec(shape["never " + n]), 0.99);
  out.happy_smile_mean = vec(smile_happy).mean();
  return out;
}

void PrintFidelity(const char* name, const Fidelity& f) {
  std::printf("%-28s", name);
  for (const auto& [c, r] : f.r) std::printf(" %s %.2f", c.c_str(), r);
  double never = 0;
  for (const auto& [n, v] : f.never_p99) never = std::max(never, v);
  std::printf(" | never-made p99 max %.3f | happy smile %.2f\n", never, f.happy_smile_mean);
}

// The retargeting solve on a real ARKit head: brunette-t animated by a known performance
// (fixtures/performer/arkit_performance.h: speech visemes, the four expressions, blinks, a
// sideways jaw), the vertices under its 36 markers as markers in mm with 0.25 mm of noise per
// coordinate (synth/retarget_recovery.h), solved with the priors and without them (the
// per-frame bounded least squares). The one-identity case: the check of the priors' strengths,
// which facemo-bench-retarget chose on other seeds; the cases production has follow.
TEST(Retarget, RecoversAKnownArkitPerformanceOnARealHead) {
  FACEMO_REQUIRE_SHARED(head, "face/brunette-t.glb");
  const FaceModel face = FaceModel::Load(head);
  const MarkerVertices map =
      ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  const FaceMeshGeometry g = face.Geometry(map.mesh);
  // The truth itself: in [0, 1], antagonists never together (the generator's promise).
  const auto truth = fixtures::GenerateArkitPerformance(8.0, 120.0, 21);
  EXPECT_GE(truth.weights.minCoeff(), 0.0);
  EXPECT_LE(truth.weights.maxCoeff(), 1.0);
  for (const auto& [a, b] : AntagonisticPairs(truth.names)) {
    const auto ia = std::find(truth.names.begin(), truth.names.end(), a) - truth.names.begin();
    const auto ib = std::find(truth.names.begin(), truth.names.end(), b) - truth.names.begin();
    EXPECT_EQ(truth.weights.row(ia).cwiseMin(truth.weights.row(ib)).maxCoeff(), 0.0) << a << b;
  }
  // Seeds other than those the strengths were chosen on (facemo-bench-retarget uses 1-3).
  for (uint64_t seed : {21, 22}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto perf = fixtures::GenerateArkitPerformance(8.0, 120.0, seed);
    FitOptions plain_options;
    plain_options.priors = false;
    const RecoveryResult with =
        EvaluateRecovery(g, map, perf.names, perf.weights, 120.0, 0.25, seed, FitOptions{});
    const RecoveryResult plain =
        EvaluateRecovery(g, map, perf.names, perf.weights, 120.0, 0.25, seed, plain_options);
    EXPECT_LE(with.weight_rmse, 0.05) << "the plain fit: " << plain.weight_rmse;
    EXPECT_LE(with.both_active, 0.1) << "the plain fit: " << plain.both_active;
    EXPECT_GE(with.jaw_open_corr, 0.9) << "the plain fit: " << plain.jaw_open_corr;
    EXPECT_LT(with.weight_rmse, plain.weight_rmse);  // the priors are what makes the difference
    // ADMM's portable steps (what a processor without AVX2 runs) solve the same problem: the
    // same weights within twice the solve's tolerance (single precision, summed in other orders).
    std::vector<std::string> labels;
    Eigen::VectorXd rest;
    const Eigen::MatrixXd markers = PerformedMarkers(
        g, map, KnownPerformance{perf.names, perf.weights, 120.0}, 0.25, seed, &labels, &rest);
    FitOptions portable;
    portable.vectorized = false;
    const Eigen::MatrixXd fast = FitFaceWeights(PrepareFaceFit(g, map, labels, rest), markers);
    const Eigen::MatrixXd slow =
        FitFaceWeights(PrepareFaceFit(g, map, labels, rest, portable), markers);
    EXPECT_LE((fast - slow).cwiseAbs().maxCoeff(), 2e-3);
    // The markers are still met: within the noise's 0.25 mm plus what the priors trade for it.
    EXPECT_LT(with.marker_rmse_mm, 0.4);
    std::printf(
        "seed %d: weight RMSE %.4f (plain %.4f), antagonists both %.3f (plain %.3f), "
        "jawOpen r %.3f (plain %.3f), marker RMSE %.3f mm (plain %.3f), %.0f frames/s\n",
        static_cast<int>(seed), with.weight_rmse, plain.weight_rmse, with.both_active,
        plain.both_active, with.jaw_open_corr, plain.jaw_open_corr, with.marker_rmse_mm,
        plain.marker_rmse_mm, static_cast<double>(with.frames) / with.seconds);
  }
}

// A performance of known ARKit weights (speech visemes, the four expressions, blinks, a sideways
// jaw: fixtures/performer/arkit_performance.h) by one real head's markers, 0.25 mm of noise,
// solved onto the other person's head. Without a calibration the solve compares the markers with
// the other head's shapes (today's solve, the baseline); with one, the performer first acts
// facemo's ROM sheet (each pose's shapes, 85-100 %, on their own head) and the solve explains the
// markers with the displacements learned from it.
TEST(CrossIdentity, AKnownPerformanceOfOneHeadOntoAnotherPerson) {
  FACEMO_REQUIRE_SHARED(a_path, "face/brunette-t.glb");
  FACEMO_REQUIRE_SHARED(b_path, "face/rpm-avatar-2.glb");
  const MarkerVertices map =
      ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  const FaceModel fa = FaceModel::Load(a_path), fb = FaceModel::Load(b_path);
  const FaceMeshGeometry a = fa.Geometry(map.mesh), b = fb.Geometry(map.mesh);
  ASSERT_EQ(a.rest.rows(), b.rest.rows());  // one topology: the truth is the same on both
  EXPECT_GT((a.rest - b.rest).rowwise().norm().maxCoeff(), 0.005f);  // but two faces
  const std::vector<std::string>& names = fixtures::ArkitBlendshapeNames();
  for (int direction = 0; direction < 2; ++direction) {
    const FaceMeshGeometry& performer = direction ? b : a;
    const FaceMeshGeometry& head = direction ? a : b;
    SCOPED_TRACE(direction ? "rpm-avatar-2 onto brunette-t" : "brunette-t onto rpm-avatar-2");
    const auto p = fixtures::GenerateArkitPerformance(8.0, 120.0, 31);
    const KnownPerformance truth{p.names, p.weights, 120.0};
    const RecoveryResult today =
        EvaluateRecovery(performer, map, head, map, truth, 0.25, 31, FitOptions{});
    // The performer's ROM, recorded with the same rig (noise, frame), and the calibration.
    std::vector<TimedLabel> poses;
    const KnownPerformance rom = ActedRom(learn::DefaultRomPoses(), names, 120.0, 5, &poses);
    std::vector<std::string> labels;
    Eigen::VectorXd rest;
    const Eigen::MatrixXd rom_markers =
        PerformedMarkers(performer, map, rom, 0.25, 6, &labels, &rest);
    const learn::Calibration cal = learn::LearnCalibration(
        AsTrajectories(labels, rom_markers, 120.0), poses, learn::DefaultRomPoses(), "ROM");
    EXPECT_EQ(cal.shapes.size(),
              39u);  // the sheet's shapes (no eye looks, mouthLeft/Right, shrugs, tongue)
    const Eigen::MatrixXd take = PerformedMarkers(performer, map, truth, 0.25, 31, &labels, &rest);
    const FaceFit fit = PrepareCalibratedFit(cal, head.target_names, labels);
    FitStats st;
    const RecoveryResult with = ScoreRecovery(fit, FitFaceWeights(fit, take, 120.0, &st), truth);
    std::printf(
        "%s: weight RMSE %.4f (today %.4f), jawOpen r %.3f (today %.3f), unused shapes max %.3f "
        "(today %.3f, above 0.1 in %.1f %% of frames), antagonists both %.3f (today %.3f)\n",
        direction ? "rpm-avatar-2 -> brunette-t" : "brunette-t -> rpm-avatar-2", with.weight_rmse,
        today.weight_rmse, with.jaw_open_corr, today.jaw_open_corr, with.unused_max,
        today.unused_max, 100 * today.unused_above_share, with.both_active, today.both_active);
    EXPECT_LE(with.weight_rmse, 0.05);
    EXPECT_GE(with.jaw_open_corr, 0.95);
    EXPECT_LE(with.unused_max, 0.1);
    EXPECT_LE(with.both_active, 0.1);
    EXPECT_LT(st.rms_residual_mm, 0.4);  // the noise's 0.25 mm and what the priors trade for it
  }
}

// The synthetic performer's recorded takes (the bundled session's first sentence in each of the
// four expressions, with their truth) onto both real heads. The performer's face is not
// either head's: its smile raises the corners 5 mm and widens them 2, brunette-t's mouthSmile
// pulls them up and back by other amounts at other places. Each truth channel must correlate with
// the ARKit shapes that name it, the shapes the performer never makes stay at rest, and a
// full-intensity smile reads as one. Today's solve (the head's shapes at the marked vertices,
// no calibration) is measured beside it on brunette-t. A third identity of another maker, Apple's
// ARKit reference face (imported from its OBJ shapes by facemo-face import, synth/obj_head.h),
// when ../shared/data has it.
TEST(CrossIdentity, ThePerformersTakesReadAsTheirExpressionsOnBothRealHeads) {
  FACEMO_REQUIRE_SHARED(a_path, "face/brunette-t.glb");
  FACEMO_REQUIRE_SHARED(b_path, "face/rpm-avatar-2.glb");
  facemo::testing::ScratchDir scratch;
  std::vector<fs::path> heads = {a_path, b_path};
  if (const fs::path apple = facemo::testing::SharedData("face/arkit-reference"); !apple.empty()) {
    ImportObjOptions o;
    o.neutral = apple / "Neutral.obj";
    o.shapes = {apple};
    o.out = scratch / "arkit-reference.glb";
    RunImportObj(o);
    heads.push_back(o.out);
  }
  const learn::Calibration cal = PerformerCalibration(7);
  const MarkerVertices map =
      ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  Eigen::VectorXd rest(3 * static_cast<Eigen::Index>(fixtures::MarkerLayout().size()));
  for (size_t k = 0; k < fixtures::MarkerLayout().size(); ++k)
    rest.segment<3>(3 * static_cast<Eigen::Index>(k)) = fixtures::MarkerLayout()[k].neutral_mm;
  for (const fs::path& path : heads) {
    SCOPED_TRACE(path.filename().string());
    const FaceModel face = FaceModel::Load(path);
    const FaceMeshGeometry g =
        face.Geometry(path.filename() == "arkit-reference.glb" ? "Neutral" : map.mesh);
    const Fidelity f = MeasureFidelity([&](const TruthTake& t, std::vector<std::string>* targets) {
      const FaceFit fit = PrepareCalibratedFit(cal, g.target_names, t.labels);
      *targets = fit.targets;
      return FitFaceWeights(fit, t.markers, 120.0);
    });
    PrintFidelity(("ROM calibration, " + path.filename().string()).c_str(), f);
    for (const auto& [channel, r] : f.r) EXPECT_GE(r, 0.8) << channel;
    for (const auto& [shape, p99] : f.never_p99) EXPECT_LE(p99, 0.1) << shape;
    EXPECT_GE(f.happy_smile_mean, 0.5);
    EXPECT_TRUE(f.warnings.empty()) << (f.warnings.empty() ? "" : *f.warnings.begin());
    if (path == a_path) {
      const Fidelity today =
          MeasureFidelity([&](const TruthTake& t, std::vector<std::string>* targets) {
            const FaceFit fit = PrepareFaceFit(g, map, t.labels, rest);
            *targets = fit.targets;
            return FitFaceWeights(fit, t.markers, 120.0);
          });
      PrintFidelity("today's solve, brunette-t.glb", today);
      EXPECT_GT(f.happy_smile_mean, today.happy_smile_mean + 0.3);
      // What the animator saw today, the warnings now say.
      EXPECT_TRUE(today.warnings.count("foreign-shape"));
      EXPECT_TRUE(today.warnings.count("happy expression-signature"));
    }
    // The lips at every P, B and M of the session's eight takes, found on the head alone
    // (synth/lip_seal.h) and held by the solve: each sealed, where the markers alone leave most
    // apart (the performer's press is not the head's closure), at a cost to the markers' fit of
    // a few hundredths of a mm. (The contact's strength was chosen on the demo's synthesis of
    // another sentence and its s026 retargets, where every strength from 20 to 200 sealed all.)
    const std::optional<LipSeal> seal = FindLipSeal(g);
    ASSERT_TRUE(seal);
    SealCount held, free;
    double free_rms = 0, held_rms = 0;
    for (const auto& take : ListTakeFolders(kSource / "fixtures/session")) {
      const TruthTake t = ReadTruthTake(take, 3);
      const FaceFit fit = PrepareCalibratedFit(cal, g.target_names, t.labels);
      const auto spans = BilabialSpans(t.phones);
      const FitContacts c = seal->Contacts(fit.targets, SealFrames(spans, 120.0, t.markers.cols()));
      FitStats fs, hs;
      const Eigen::MatrixXd w_free = FitFaceWeights(fit, t.markers, 120.0, &fs);
      const Eigen::MatrixXd w_held = FitFaceWeights(fit, t.markers, 120.0, &hs, &c);
      for (auto [count, w] : {std::pair{&free, &w_free}, std::pair{&held, &w_held}}) {
        const SealCount s = CountSealed(*seal, spans, fit.targets, *w, 120.0);
        count->sealed += s.sealed, count->bilabials += s.bilabials;
      }
      free_rms = std::max(free_rms, fs.rms_residual_mm);
      held_rms = std::max(held_rms, hs.rms_residual_mm);
    }
    std::printf(
        "%s lips: %d of %d bilabials sealed held (residual %.3f mm), %d without (%.3f mm)\n",
        path.filename().string().c_str(), held.sealed, held.bilabials, held_rms, free.sealed,
        free_rms);
    EXPECT_GE(held.bilabials, 12);
    EXPECT_EQ(held.sealed, held.bilabials);
    EXPECT_LE(held_rms, free_rms + 0.05);
  }
}

// A head that names only VRM presets (a VRoid export's expressions: no ARKit shape at all),
// solved with the performer's ROM calibration through each preset's usual ARKit mix
// (PresetRecipes): the performer's session takes read as their channels in the presets that show
// them, where without the mixes the calibration could not be used on this head at all.
TEST(CrossIdentity, APresetOnlyHeadReadsThePerformerThroughTheMixes) {
  const learn::Calibration cal = PerformerCalibration(7);
  const std::vector<std::string> presets = {"aa",    "ih",  "ou",      "ee",        "oh",   "happy",
                                            "angry", "sad", "relaxed", "surprised", "blink"};
  std::map<std::string, std::vector<double>> truth, shape;
  const std::vector<std::pair<std::string, std::string>> reads = {
      {"jaw_mm", "aa"},        {"corner_up", "happy"},
      {"brow_lower", "angry"}, {"brow_inner_raise", "sad"},
      {"blink", "blink"},      {"protrusion_mm", "ou"}};
  uint64_t seed = 300;
  for (const auto& take : ListTakeFolders(kSource / "fixtures/session")) {
    const TruthTake t = ReadTruthTake(take, ++seed);
    const FaceFit fit = PrepareCalibratedFit(cal, presets, t.labels);
    // Every preset whose mix the performer's ROM calibrated (not surprised: its ROM take does not
    // record the eyes_wide pose, so eyeWide* are not in the calibration).
    EXPECT_EQ(fit.composite.size(), presets.size() - 1);
    EXPECT_EQ(std::find(fit.composite.begin(), fit.composite.end(), "surprised"),
              fit.composite.end());
    const Eigen::MatrixXd w = FitFaceWeights(fit, t.markers, 120.0);
    for (const auto& [channel, preset] : reads) {
      const auto row =
          std::find(fit.targets.begin(), fit.targets.end(), preset) - fit.targets.begin();
      for (Eigen::Index f = 0; f < w.cols(); ++f) {
        truth[channel].push_back(t.channel.at(channel)(f));
        shape[channel].push_back(w(row, f));
      }
    }
  }
  auto vec = [](const std::vector<double>& v) {
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  };
  for (const auto& [channel, preset] : reads) {
    const double r = Correlation(vec(truth[channel]), vec(shape[channel]));
    std::printf("preset %s follows %s: r = %.2f\n", preset.c_str(), channel.c_str(), r);
    EXPECT_GE(r, 0.7) << preset << " / " << channel;
  }
  // Without the mixes (a head of other names), nothing of the calibration reaches it.
  EXPECT_THROW(PrepareCalibratedFit(cal, {"Fcl_MTH_A", "Fcl_EYE_Close"}, cal.markers), Error);
}

// The calibration file round-trips; bad ROM takes and files are refused naming what is wrong.
TEST(RomCalibration, RoundTripsAndRefusesWhatItCannotLearn) {
  const learn::Calibration cal = PerformerCalibration(7);
  EXPECT_EQ(cal.shapes.size(), 25u);  // the performer's 16 poses
  for (const auto& p : cal.poses) EXPECT_LT(p.residual_mm, 0.05) << p.name;
  facemo::testing::ScratchDir dir;
  cal.Write(dir.path() / "calibration.json");
  const learn::Calibration back = learn::Calibration::Read(dir.path() / "calibration.json");
  EXPECT_EQ(back.shapes, cal.shapes);
  EXPECT_EQ(back.markers, cal.markers);
  EXPECT_LT((back.columns_mm - cal.columns_mm).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((back.rest_mm - cal.rest_mm).cwiseAbs().maxCoeff(), 1e-9);
  // The learned smile: the left corner rises (y) on the Left shape, not at all on the Right.
  const auto k = std::find(cal.markers.begin(), cal.markers.end(), "LCL") - cal.markers.begin();
  const auto sl =
      std::find(cal.shapes.begin(), cal.shapes.end(), "mouthSmileLeft") - cal.shapes.begin();
  const auto sr =
      std::find(cal.shapes.begin(), cal.shapes.end(), "mouthSmileRight") - cal.shapes.begin();
  EXPECT_NEAR(cal.columns_mm(3 * k + 1, sl), 5.0, 0.5);  // the performer's 5 mm
  EXPECT_EQ(cal.columns_mm(3 * k + 1, sr), 0.0);
  auto expect_error = [](auto f, const std::string& words) {
    try {
      f();
      ADD_FAILURE() << "no error; expected one naming " << words;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  const fixtures::RomPerformance rom = fixtures::PerformRom(120.0, 7);
  MarkerTrajectories m;
  m.labels = {"A", "B", "C", "D"};
  m.rate_hz = 120;
  m.Resize(rom.articulators.rows());
  for (int64_t f = 0; f < m.frame_count; ++f)
    for (int j = 0; j < 4; ++j) {
      m.set_position(f, j, Eigen::Vector3f(j, f % 3, 0));
      m.flags[m.sample_index(f, j)] = 0;
    }
  std::vector<TimedLabel> labels = rom.poses;
  labels.push_back({1, 2, "moonwalk"});
  expect_error([&] { learn::LearnCalibration(m, labels, learn::DefaultRomPoses(), "r.lab"); },
               "pose label 'moonwalk' is not a pose of the table");
  labels = {rom.poses[1]};
  expect_error([&] { learn::LearnCalibration(m, labels, learn::DefaultRomPoses(), "r.lab"); },
               "no interval labelled 'neutral'");
  // The performer's ROM with its head frame turned a quarter about z (x now runs up the face).
  {
    MarkerTrajectories turned;
    for (const auto& spec : fixtures::MarkerLayout()) turned.labels.push_back(spec.label);
    turned.rate_hz = 120;
    turned.Resize(rom.articulators.rows());
    for (int64_t f = 0; f < turned.frame_count; ++f) {
      const Eigen::MatrixX3d p =
          fixtures::FaceInHead(rom.articulators.row(f), rom.expression.row(f), rom.blinks(f));
      for (int j = 0; j < turned.marker_count(); ++j) {
        turned.set_position(f, j, Eigen::Vector3f(-p(j, 1) - 5, p(j, 0), p(j, 2) - 108));
        turned.flags[turned.sample_index(f, j)] = 0;
      }
    }
    expect_error(
        [&] { learn::LearnCalibration(turned, rom.poses, learn::DefaultRomPoses(), "r.lab"); },
        "not mirror-symmetric across x = 0");
  }
  labels = {rom.poses[0], rom.poses[1]};
  for (int64_t f = 0; f < m.frame_count; ++f) m.flags[m.sample_index(f, 2)] = kSampleOccluded;
  expect_error([&] { learn::LearnCalibration(m, labels, learn::DefaultRomPoses(), "r.lab"); },
               "marker C has no sample in the hold of pose");
  {
    std::ofstream(dir.path() / "short.json")
        << R"({"format": "facemo-calibration", "version": 1, "markers": ["A", "B"],
               "rest_mm": [0, 0, 0, 0, 0, 0], "shapes_mm": {"jawOpen": [1, 2, 3]}})";
  }
  expect_error([&] { learn::Calibration::Read(dir.path() / "short.json"); }, "shapes_mm.jawOpen");
  // A head without the calibration's shapes, a motion without its markers.
  expect_error(
      [&] {
        PrepareCalibratedFit(cal, {"Fcl_MTH_A", "Fcl_EYE_Close"}, cal.markers);
      },
      "the head has none of the calibration's");
  expect_error(
      [&] {
        PrepareCalibratedFit(cal, {"jawOpen"}, {"UL", "LL"});
      },
      "only 2 of its 36 markers");
}

// The capture technician's path, every step an executable: the performer's ROM take and a
// recorded happy take (the bundled session's) through facemo-clean and facemo-normalize, the
// calibration from the ROM, then facemo-retarget onto the other person's head. The weights follow
// the take's truth; the outputs are all there; bad input is refused whole.
TEST(RetargetTool, ACapturedTakeOntoAnotherPersonsHead) {
  FACEMO_REQUIRE_SHARED(head, "face/rpm-avatar-2.glb");
  using facemo::testing::RunFacemo;
  facemo::testing::ScratchDir dir;
  const std::string d = dir.path().string();
  auto run = [&](const std::string& verb, const std::vector<std::string>& args) {
    const auto r = RunFacemo(verb, args);
    EXPECT_EQ(r.exit_code, 0) << verb << ": " << r.err;
    return r;
  };
  run("fixture", {"--quiet", "--out", d + "/raw", "--rom", "rom", "--seed", "3"});
  run("clean", {"--quiet", d + "/raw/rom", "-o", d + "/rom-clean"});
  run("normalize",
      {"--quiet", d + "/rom-clean", "--reference", d + "/rom-clean", "-o", d + "/rom"});
  run("learn", {"--quiet", "rom", d + "/rom", "-o", d + "/cal"});
  const fs::path happy = kSource / "fixtures/session/s026_happy";
  run("clean", {"--quiet", happy.string(), "-o", d + "/happy-clean"});
  run("normalize",
      {"--quiet", d + "/happy-clean", "--reference", d + "/rom-clean", "-o", d + "/happy"});
  const std::string cal = d + "/cal/calibration.json";
  run("retarget", {"--quiet", d + "/happy", "--face", head.string(), "--calibration", cal, "-o",
                   d + "/out", "--strict"});
  for (const char* f :
       {"weights.csv", "face.glb", "report.md", "plots/retarget.png", "preview.mp4"})
    EXPECT_TRUE(fs::exists(dir.path() / "out" / f)) << f;
  // The viewer plays the take's own sound (where this build bundles three.js).
  if (ViewerAvailable()) {
    EXPECT_TRUE(fs::exists(dir.path() / "out/viewer.html"));
    EXPECT_TRUE(fs::exists(dir.path() / "out/speech.wav"));
  }
  // The weights against the take's truth: the smile with the corners, the jaw with the jaw.
  std::vector<std::string> header;
  const auto rows = ReadCsvNumbers(dir.path() / "out/weights.csv", &header);
  const TruthTake truth = ReadTruthTake(happy, 1);
  auto column = [&](const std::string& name) {
    const auto c = std::find(header.begin(), header.end(), name) - header.begin();
    Eigen::VectorXd v(static_cast<Eigen::Index>(rows.size()));
    for (size_t f = 0; f < rows.size(); ++f)
      v(static_cast<Eigen::Index>(f)) = rows[f][static_cast<size_t>(c)];
    return v;
  };
  ASSERT_EQ(static_cast<Eigen::Index>(rows.size()), truth.channel.at("corner_up").size());
  const Eigen::VectorXd smile = (column("mouthSmileLeft") + column("mouthSmileRight")) / 2;
  EXPECT_GE(Correlation(smile, truth.channel.at("corner_up")), 0.8);
  EXPECT_GE(smile.mean(), 0.5);
  EXPECT_GE(Correlation(column("jawOpen"), truth.channel.at("jaw_mm")), 0.8);
  // Without a calibration, onto the bundled face's own marked vertices with the rest at frame 10
  // of a take normalized without cleaning: EYE_IN_L and NOSE_BRIDGE are in gaps there (frames
  // 4-33, 3-54), so the fit leaves them out by name instead of aligning the face to missing
  // points.
  run("normalize",
      {"--quiet", happy.string(), "--reference", d + "/rom-clean", "-o", d + "/happy-gappy"});
  run("retarget", {"--quiet", d + "/happy-gappy", "--face",
                   (kSource / "fixtures/face/default-face.glb").string(), "--rest-frame", "10",
                   "--no-preview", "--no-viewer", "-o", d + "/gappy"});
  {
    const std::string report = facemo::testing::ReadFileBytes(dir.path() / "gappy/report.md");
    EXPECT_NE(report.find("left out (not in the motion, or no sample at rest): 2 (EYE_IN_L, "
                          "NOSE_BRIDGE)"),
              std::string::npos)
        << report;
  }
  // A calibration in another head frame (its neutral moved 10 mm, as a ROM take normalized onto
  // another reference would be): the take's rest does not meet it, and --strict says so.
  {
    learn::Calibration moved = learn::Calibration::Read(cal);
    moved.rest_mm.array() += 10.0 / std::sqrt(3.0);
    moved.Write(dir.path() / "moved.json");
  }
  {
    const auto r = RunFacemo(
        "retarget", {d + "/happy", "--face", head.string(), "--calibration", d + "/moved.json",
                     "--no-preview", "--no-viewer", "--strict", "-o", d + "/moved"});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("[head-frame]"), std::string::npos) << r.err;
  }
  // Refused, naming what is wrong, nothing written: a take that is not normalized, a marker set
  // the marker-vertex file does not know, an output that exists.
  auto refused = [&](const std::vector<std::string>& args, const std::string& words) {
    const auto r = RunFacemo("retarget", args);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(words), std::string::npos) << r.err;
  };
  refused({d + "/happy-clean", "--face", head.string(), "--calibration", cal, "-o", d + "/x"},
          "no normalize record");
  // The bundled face has three ARKit names (jawOpen, mouthPucker, browInnerUp): --strict says
  // which of the speaker's shapes it cannot show, and keeps the output to look at.
  refused({d + "/happy", "--face", (kSource / "fixtures/face/default-face.glb").string(),
           "--calibration", cal, "-o", d + "/default", "--strict"},
          "22 of the calibration's 25 shapes are not targets of");
  EXPECT_TRUE(fs::exists(dir.path() / "default/weights.csv"));
  {
    std::ofstream(dir.path() / "mv.json")
        << R"({"format": "facemo-marker-vertices", "version": 1, "mesh": "Wolf3D_Head",
               "vertices": {"UL": 1, "CHEEK_PATCH_9": 2}})";
  }
  refused(
      {d + "/happy", "--face", head.string(), "--marker-vertices", d + "/mv.json", "-o", d + "/x"},
      "no marker CHEEK_PATCH_9");
  refused({d + "/happy", "--face", head.string(), "--calibration", cal, "-o", d + "/out"},
          "exists");
  EXPECT_FALSE(fs::exists(dir.path() / "x"));
  EXPECT_FALSE(fs::exists(dir.path() / "x.partial"));
}

}  // namespace
}  // namespace facemo::synth
