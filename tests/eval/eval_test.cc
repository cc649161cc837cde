// eval: the baselines and the scoring on synthetic trajectories whose answers are known, the
// dominance fit recovering the parameters that made its data, and the reference numbers an
// independent implementation measured on the real EMA sets (skipped without ../shared/data).
#include "eval/evaluation.h"
#include "eval/same_words.h"
#include "eval/settings.h"

#include <gtest/gtest.h>

#include <random>

#include <cmath>

#include "tests/support/testing.h"

namespace facemo::eval {
namespace {

// One sensor (3 coordinates) at 100 Hz with phones A B A B ... of 0.2 s; shapes A = 0, B = 10 mm
// in y; the trajectory given by `curve` between phone middles.
learn::LipTake Alternating(int phones, const std::function<double(double u)>& curve) {
  learn::LipTake t;
  t.rate_hz = 100;
  const int frames = phones * 20;
  t.frames = Eigen::MatrixXd::Zero(3, frames);
  t.valid.assign(static_cast<size_t>(frames), true);
  for (int i = 0; i < phones; ++i) t.phones.push_back({0.2 * i, 0.2 * (i + 1), i % 2 ? "B" : "A"});
  for (int f = 0; f < frames; ++f) {
    const double time = f / 100.0;
    const double pos = std::clamp((time - 0.1) / 0.2, 0.0, phones - 1.0);
    const int i = static_cast<int>(std::floor(pos));
    const double u = pos - i;
    const double a = i % 2 ? 10.0 : 0.0, b = i % 2 ? 0.0 : 10.0;
    t.frames(1, f) = a + (b - a) * curve(u);
  }
  return t;
}

TEST(Baselines, LinearAndCosineReproduceTheirOwnTrajectoriesExactly) {
  const auto lin = Alternating(12, [](double u) { return u; });
  const auto cos = Alternating(12, [](double u) { return 0.5 - 0.5 * std::cos(M_PI * u); });
  const KeyShapes keys = PhoneMiddleKeyShapes({lin});
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_NEAR(keys.at("B")(1), 10.0, 1e-12);
  const Score a = ScoreTake(lin, SynthesizeTake(Method::kLinear, lin, keys, {}));
  EXPECT_LT(a.rmse_mm, 1e-9);
  EXPECT_GT(a.correlation, 0.999999);
  const Score b = ScoreTake(cos, SynthesizeTake(Method::kCosine, cos, keys, {}));
  EXPECT_LT(b.rmse_mm, 1e-9);
  // Linear on the cosine trajectory: the known gap between the two curves.
  const Score c = ScoreTake(cos, SynthesizeTake(Method::kLinear, cos, keys, {}));
  double sq = 0;
  int n = 0;
  for (double u = 0; u < 1; u += 0.05, ++n)
    sq += std::pow(10 * (u - (0.5 - 0.5 * std::cos(M_PI * u))), 2);
  EXPECT_NEAR(c.rmse_mm, std::sqrt(sq / n), 0.05);
  // Velocity error 0 where positions match; the worst phones are named.
  EXPECT_LT(a.velocity_rmse_mm_s, 1e-6);
  EXPECT_FALSE(c.worst_phones.empty());
}

TEST(Baselines, DominanceFitRecoversTheParametersThatMadeItsData) {
  // Data made by the dominance model itself (theta 25, c 1).
  auto take = Alternating(14, [](double u) { return u; });
  const KeyShapes keys = {{"A", Eigen::Vector3d(0, 0, 0)}, {"B", Eigen::Vector3d(0, 10, 0)}};
  DominanceModel truth;
  truth.theta = 25, truth.c = 1.0;
  take.frames = SynthesizeTake(Method::kDominance, take, keys, {.dominance = &truth});
  const DominanceModel fit = FitDominance({take}, keys);
  EXPECT_DOUBLE_EQ(fit.theta, 25.0);
  EXPECT_DOUBLE_EQ(fit.c, 1.0);
  const Score s =
      ScoreTake(take, SynthesizeTake(Method::kDominance, take, keys, {.dominance = &fit}));
  EXPECT_LT(s.rmse_mm, 1e-6);
}

TEST(Baselines, UnseenPhonesFollowThePolicyAndSlicesKeepTime) {
  auto take = Alternating(6, [](double u) { return u; });
  take.phones[2].label = "C";  // never in training
  const KeyShapes keys = {{"A", Eigen::Vector3d(0, 0, 0)}, {"B", Eigen::Vector3d(0, 10, 0)}};
  const Eigen::MatrixXd skip = SynthesizeTake(Method::kLinear, take, keys, {});
  const Eigen::MatrixXd mean =
      SynthesizeTake(Method::kLinear, take, keys, {}, nullptr, UnseenPolicy::kMeanKey);
  // At C's middle (0.5 s = frame 50): skipping interpolates B (0.3 s) to B (0.7 s) = 10; the
  // mean key is 5.
  EXPECT_NEAR(skip(1, 50), 10.0, 1e-9);
  EXPECT_NEAR(mean(1, 50), 5.0, 1e-9);
  const auto s = Slice(take, 0.4, 1.2);
  EXPECT_EQ(s.phones.size(), 4u);
  EXPECT_EQ(s.frames.cols(), take.frames.cols());
  EXPECT_FALSE(s.valid[10]);
  EXPECT_TRUE(s.valid[50]);
}

TEST(Scoring, PhoneClassErrorsMeasureApertureAtClosuresAndProtrusionAtRounding) {
  // Two sensors, UL and LL, 100 Hz; phones sil M AA UW sil of 0.2 s. Recorded: the lips 10 mm
  // apart everywhere, protruded 0. Synthesised: 2 mm wider apart at M's middle (frame 30), 1 mm
  // more forward (y) at UW's middle (frame 70).
  learn::LipTake t;
  t.rate_hz = 100;
  t.frames = Eigen::MatrixXd::Zero(6, 100);
  t.frames.row(5).setConstant(-10);  // LL 10 mm below UL (z up)
  t.valid.assign(100, true);
  const char* labels[] = {"sil", "M", "AA1", "UW", "sil"};
  for (int i = 0; i < 5; ++i) t.phones.push_back({0.2 * i, 0.2 * (i + 1), labels[i]});
  Eigen::MatrixXd y = t.frames;
  y(5, 30) = -12;
  y(1, 70) = y(4, 70) = 1;
  const LipFrame lips = LipFrame::Of({"UL", "LL"}, 2, 1, PhoneSet::kArpabet);
  const Score s = ScoreTake(t, y, &lips);
  ASSERT_EQ(s.classes.count("bilabial_aperture"), 1u);
  EXPECT_NEAR(s.classes.at("bilabial_aperture").MeanAbs(), 2.0, 1e-12);
  EXPECT_NEAR(s.classes.at("bilabial_aperture").Bias(), 2.0, 1e-12);
  EXPECT_NEAR(s.classes.at("bilabial_aperture").MeanRecorded(), 10.0, 1e-12);
  EXPECT_NEAR(s.classes.at("rounded_protrusion").Bias(), 1.0, 1e-12);
  EXPECT_NEAR(s.classes.at("open_aperture").MeanAbs(), 0.0, 1e-12);  // AA1: stress dropped
  EXPECT_EQ(s.classes.count("spread_width"), 0u);                    // no corners, no IY
  EXPECT_EQ(s.classes.at("bilabial_aperture").judged, 0);  // no closure threshold, none judged
  // With the train takes' widest closure at 11 mm: the recorded M is closed, the synthesised
  // one (12 mm) is not.
  LipFrame judged = lips;
  judged.closed_mm = 11;
  const ClassError c = ScoreTake(t, y, &judged).classes.at("bilabial_aperture");
  EXPECT_EQ(c.judged, 1);
  EXPECT_EQ(c.ClosedShare(), 0.0);
  EXPECT_EQ(c.RecordedClosedShare(), 1.0);
  // Without the lip frame, no classes; pooled scores add the class counts.
  EXPECT_TRUE(ScoreTake(t, y).classes.empty());
  const Score pooled = PoolScores({s, s});
  EXPECT_EQ(pooled.classes.at("bilabial_aperture").count, 2);
  EXPECT_NEAR(pooled.rmse_mm, s.rmse_mm, 1e-12);
  EXPECT_EQ(pooled.frames, 2 * s.frames);
}

TEST(Scoring, PredictedDurationsOfATakeLikeItsTrainingReproduceItsTiming) {
  // Every A and B lasts 0.2 s in training, so the predicted timing is the take's own and the
  // stretched synthesis of the take's own trajectory is the take.
  const auto take = Alternating(10, [](double u) { return u; });
  const DurationModel d = LearnDurations({take}, PhoneSet::kArpabet);
  EXPECT_NEAR(d.Predict("A", PhoneSet::kArpabet), 0.2, 1e-12);
  EXPECT_NEAR(d.Predict("ZZZ", PhoneSet::kArpabet), 0.2, 1e-12);  // every phone's mean
  const learn::LipTake re = RetimeTake(take, d, PhoneSet::kArpabet);
  ASSERT_EQ(re.phones.size(), take.phones.size());
  EXPECT_NEAR(re.phones.back().end_s, take.phones.back().end_s, 1e-9);
  Eigen::MatrixXd own = Eigen::MatrixXd::Zero(3, re.frames.cols());
  own.leftCols(take.frames.cols()) = take.frames;
  EXPECT_LT(ScoreTake(take, StretchOnto(take, re, own)).rmse_mm, 1e-9);
  // Twice as slow a prediction, stretched back, still lands on the recording's phone middles.
  DurationModel slow = d;
  slow.phone_s = {{"A", 0.4}, {"B", 0.4}};
  const learn::LipTake re2 = RetimeTake(take, slow, PhoneSet::kArpabet);
  const KeyShapes keys = PhoneMiddleKeyShapes({take});
  const Eigen::MatrixXd y2 = SynthesizeTake(Method::kLinear, re2, keys, {});
  EXPECT_LT(ScoreTake(take, StretchOnto(take, re2, y2)).rmse_mm, 0.05);
}

TEST(Settings, FoldsPoolEveryTestTakeAndRunTheSameInParallel) {
  std::vector<learn::LipTake> takes;
  for (int k = 0; k < 6; ++k) {
    auto t = Alternating(10 + k, [k](double u) { return std::pow(u, 1.0 + 0.1 * k); });
    t.name = "t" + std::to_string(k);
    takes.push_back(t);
  }
  Setting s;
  s.name = "toy";
  for (int fold = 0; fold < 3; ++fold) {
    Fold f;
    for (int i = 0; i < 6; ++i) (i / 2 == fold ? f.test : f.train).push_back(takes[i]);
    s.folds.push_back(f);
  }
  learn::CoartOptions options;
  options.dimensions = 2;  // of the toy's 3 coordinates
  const SettingResult one = EvaluateSetting(s, options, 1);
  const SettingResult two = EvaluateSetting(s, options, 2);
  ASSERT_EQ(one.unit_names.size(), 6u);
  EXPECT_EQ(one.unit_names, two.unit_names);
  EXPECT_EQ(one.learned_per_fold.size(), 3u);
  for (const char* m :
       {"learned", "deng2006", "trajectory", "window", "fusion", "linear", "cosine", "dominance"}) {
    EXPECT_EQ(one.scores.at(m).rmse_mm, two.scores.at(m).rmse_mm) << m;
    ASSERT_EQ(one.units.at(m).size(), 6u);
    double sq = 0, n = 0;
    for (const auto& [e, f] : one.units.at(m)) sq += e, n += f;
    EXPECT_NEAR(one.scores.at(m).rmse_mm, std::sqrt(sq / n), 1e-9) << m;
    EXPECT_TRUE(std::isfinite(one.predicted.at(m).rmse_mm)) << m;
  }
}

// The reference numbers an independent implementation measured on the same setup (docs/eval.md).
TEST(RealRecordings, BaselinesReproduceTheReferenceNumbers) {
  FACEMO_REQUIRE_SHARED(xrmb, "ema/xrmb-jw11/jw11_tp005.txy");
  FACEMO_REQUIRE_SHARED(normal, "ema/haskins-f01/F01_B01_S01_R01_N.ema.csv");
  FACEMO_REQUIRE_SHARED(fast, "ema/haskins-f01/F01_B01_S01_R01_F.ema.csv");
  facemo::testing::ScratchDir dir;
  for (const auto& [src, name] : {std::pair{xrmb, "x"}, {normal, "n"}, {fast, "f"}}) {
    const auto r =
        facemo::testing::RunFacemo("import", {src.string(), "-o", (dir / name).string(), "-q"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  // XRMB "sa": repetitions 1-5 train, 6-9 test (UL, LL, MNI).
  const auto take = learn::ReadLipTake(dir / "x", {"UL", "LL", "JAW"});
  double split = 0;
  int a = 0;
  for (const auto& p : take.phones)
    if (p.label == "a" && ++a == 5) split = p.end_s;
  const auto x = Evaluate("xrmb", {Slice(take, 0, split)}, {Slice(take, split, 1e9)},
                          learn::CoartOptions{}, 2, 3);
  // The repetitions of the leave-one-out setting: nine, the fifth ending at that split.
  const auto reps = XrmbRepetitions(take, "jw11_tp005");
  ASSERT_EQ(reps.size(), 9u);
  size_t valid = 0;
  for (const auto& r : reps) {
    EXPECT_EQ(r.phones.size(), take.phones.size());  // the text stays, the motion is masked
    valid += static_cast<size_t>(std::count(r.valid.begin(), r.valid.end(), true));
  }
  EXPECT_EQ(valid, static_cast<size_t>(std::count(take.valid.begin(), take.valid.end(), true)));
  const auto last_valid = [](const learn::LipTake& r) {
    for (size_t f = r.valid.size(); f-- > 0;)
      if (r.valid[f]) return f / r.rate_hz;
    return -1.0;
  };
  EXPECT_LT(last_valid(reps[4]), split);
  EXPECT_GT(last_valid(reps[4]), split - 2 / take.rate_hz);
  EXPECT_NEAR(x.scores.at("linear").rmse_mm, 2.542, 0.02);
  EXPECT_NEAR(x.scores.at("cosine").rmse_mm, 1.923, 0.02);
  EXPECT_NEAR(x.scores.at("dominance").rmse_mm, 1.675, 0.02);
  // Haskins, learned at fast rate, scored at normal rate (UL, LL, ML, JAW): linear 2.402.
  const std::vector<std::string> s = {"UL", "LL", "LCL", "JAW"};
  const auto n = learn::ReadLipTake(dir / "n", s), f = learn::ReadLipTake(dir / "f", s);
  const auto h = Evaluate("haskins", {f}, {n}, learn::CoartOptions{}, 1, 1);
  EXPECT_NEAR(h.scores.at("linear").rmse_mm, 2.402, 0.01);
  // Learned at normal rate, scored at fast: the reference's 2.567 (linear) is not reproduced
  // (docs/eval.md: the fast take has a phone the normal one lacks); ours stays close to it.
  const auto h2 = Evaluate("haskins", {n}, {f}, learn::CoartOptions{}, 1, 1);
  EXPECT_GT(h2.scores.at("linear").rmse_mm, 2.2);
  EXPECT_LT(h2.scores.at("linear").rmse_mm, 2.7);
}

// A take of `labels` with phone durations `durations` (s) at 100 Hz whose one sensor follows
// g(phone index + fraction of the phone): the same words at any rate share g.
learn::LipTake SpokenAt(const std::vector<std::string>& labels,
                        const std::vector<double>& durations) {
  learn::LipTake t;
  t.rate_hz = 100;
  double start = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    t.phones.push_back({start, start + durations[i], labels[i]});
    start += durations[i];
  }
  const int frames = static_cast<int>(std::floor(start * 100)) + 1;
  t.frames = Eigen::MatrixXd::Zero(3, frames);
  t.valid.assign(static_cast<size_t>(frames), true);
  for (int f = 0; f < frames; ++f) {
    const double time = f / 100.0;
    size_t i = 0;
    while (i + 1 < t.phones.size() && t.phones[i].end_s <= time) ++i;
    const auto& p = t.phones[i];
    const double pos = i + std::clamp((time - p.start_s) / (p.end_s - p.start_s), 0.0, 1.0);
    t.frames(1, f) = 10 * std::sin(1.7 * pos);
    t.frames(2, f) = 3 * std::cos(0.9 * pos);
  }
  return t;
}

TEST(SameWords, ATakeOfTheSameWordsAtAnotherRateIsWarpedOntoTheTest) {
  const std::vector<std::string> words = {"sil", "DH", "IH1", "S", "W", "AA1", "Z", "sil"};
  const auto fast = SpokenAt(words, {0.2, 0.05, 0.07, 0.09, 0.05, 0.1, 0.08, 0.2});
  const auto slow = SpokenAt(words, {0.3, 0.08, 0.12, 0.1, 0.09, 0.2, 0.1, 0.3});
  // The pauses are left out of the words (their lengths differ), stress digits dropped.
  const auto spoken = SpokenPhones(fast);
  ASSERT_EQ(spoken.size(), 6u);
  EXPECT_EQ(spoken[1].label, "IH");
  const auto y = SameWordsReference(slow, {fast});
  ASSERT_TRUE(y.has_value());
  // Inside the words the warp recovers the slow take from the fast one up to the linear
  // interpolation between the fast take's frames (curvature x (10 ms)^2 / 8 of a phone as short
  // as 50 ms, about 0.1 mm); outside them it holds the first and last word frames.
  double worst = 0;
  for (Eigen::Index f = 0; f < slow.frames.cols(); ++f) {
    const double t = f / slow.rate_hz;
    if (t < 0.3 || t > 0.3 + 0.69) continue;  // the slow take's words
    worst = std::max(worst, (y->col(f) - slow.frames.col(f)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 0.15);
  // A second rendition, half of it masked, averages with the first where it is valid.
  auto masked = learn::Mask(fast, 0, 0.45);
  const auto y2 = SameWordsReference(slow, {fast, masked});
  ASSERT_TRUE(y2.has_value());
  EXPECT_LT((*y2 - *y).cwiseAbs().maxCoeff(), 0.15);
  // Other words (more than a tenth of the phones changed) have no reference.
  auto other = words;
  other[2] = "UW1", other[5] = "IY1";
  EXPECT_FALSE(
      SameWordsReference(slow, {SpokenAt(other, {0.2, 0.05, 0.07, 0.09, 0.05, 0.1, 0.08, 0.2})})
          .has_value());
}

TEST(Baselines, BootstrapRatioOfPairedUnits) {
  // Errors a quarter of the baseline's in every unit: RMSE ratio 0.5, and so every resample.
  std::vector<std::pair<double, double>> base, half;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> e(1, 10);
  for (int i = 0; i < 8; ++i) {
    const double sq = e(rng), frames = 100 + 10 * i;
    base.push_back({sq * frames, frames});
    half.push_back({0.25 * sq * frames, frames});
  }
  const RatioInterval r = BootstrapRmseRatio(half, base);
  EXPECT_NEAR(r.ratio, 0.5, 1e-12);
  EXPECT_NEAR(r.low, 0.5, 1e-12);
  EXPECT_NEAR(r.high, 0.5, 1e-12);
  EXPECT_EQ(r.units, 8);
  // Unit-to-unit variation widens the interval around the pooled ratio.
  for (size_t i = 0; i < half.size(); ++i) half[i].first *= i % 2 ? 0.5 : 1.5;
  const RatioInterval w = BootstrapRmseRatio(half, base);
  EXPECT_LT(w.low, w.ratio);
  EXPECT_GT(w.high, w.ratio);
  EXPECT_TRUE(std::isnan(BootstrapRmseRatio({}, base).ratio));
}

}  // namespace
}  // namespace facemo::eval
