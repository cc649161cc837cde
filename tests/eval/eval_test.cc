// eval: the baselines and the scoring on synthetic trajectories whose answers are known, the
// dominance fit recovering the parameters that made its data, and the reference numbers an
// independent implementation measured on the real EMA sets (skipped without ../shared/data).
#include "eval/evaluation.h"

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

// The reference numbers of issue #10 (an independent implementation, same setup).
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
