// learn: EM-PCA against Eigen's SVD, NNLS against exhaustive active sets, recovery of known
// co-articulation curves from constructed data, the model files' round trips and bad files, real
// EMA recordings, the RBF mapping and the pairs folder. Needs no session
// (tests/learn/learn_session_test.cc has the performer's).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/error.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "ingest/importers.h"
#include "learn/coart_select.h"
#include "learn/coarticulation.h"
#include "learn/contact.h"
#include "learn/em_pca.h"
#include "learn/expression_space.h"
#include "learn/fusion.h"
#include "learn/key_visemes.h"
#include "learn/pentadiagonal.h"
#include "learn/rbf.h"
#include "learn/trajectory.h"
#include "learn/window.h"
#include "tests/support/testing.h"

namespace facemo::learn {
namespace {

using facemo::testing::ScratchDir;

Eigen::MatrixXd LowRankData(int d, int n, int rank, double noise, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd basis(d, rank), z(rank, n), e(d, n);
  for (Eigen::Index i = 0; i < basis.size(); ++i) basis.data()[i] = g(rng);
  for (int r = 0; r < rank; ++r) {
    for (int j = 0; j < n; ++j) z(r, j) = g(rng) * (rank - r) * 3.0;  // distinct variances
  }
  for (Eigen::Index i = 0; i < e.size(); ++i) e.data()[i] = g(rng) * noise;
  Eigen::VectorXd mean = Eigen::VectorXd::LinSpaced(d, -5, 5);
  return (basis * z + e).colwise() + mean;
}

TEST(EmPca, SameSubspaceAndVarianceAsTheSvd) {
  const Eigen::MatrixXd data = LowRankData(30, 3000, 8, 0.3, 7);
  const Pca em = EmPca(data, 5);
  const Pca svd = SvdPca(data, 5);
  // Principal angles: the singular values of Q_em^T Q_svd are the cosines.
  const Eigen::VectorXd cosines =
      (em.components.transpose() * svd.components).jacobiSvd().singularValues();
  EXPECT_GT(cosines.minCoeff(), 1 - 1e-9);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(em.variances(i), svd.variances(i), 1e-8 * svd.variances(i)) << i;
    EXPECT_GT(em.components.col(i).dot(svd.components.col(i)), 1 - 1e-6) << i;  // same order, sign
  }
  EXPECT_NEAR(em.explained(), svd.explained(), 1e-10);
  EXPECT_NEAR(em.total_variance, svd.total_variance, 1e-9 * svd.total_variance);
  EXPECT_TRUE(
      (em.components.transpose() * em.components).isApprox(Eigen::MatrixXd::Identity(5, 5), 1e-12));
  // Projection and reconstruction are inverse on the subspace.
  const Eigen::VectorXd c = em.Project(data.col(3));
  EXPECT_TRUE(em.Project(em.Reconstruct(c)).isApprox(c, 1e-10));
}

TEST(EmPca, RefusesImpossibleInput) {
  EXPECT_THROW(EmPca(Eigen::MatrixXd::Random(5, 1), 1), Error);
  EXPECT_THROW(EmPca(Eigen::MatrixXd::Random(5, 10), 6), Error);
  Eigen::MatrixXd bad = Eigen::MatrixXd::Random(5, 10);
  bad(2, 3) = std::nan("");
  EXPECT_THROW(EmPca(bad, 2), Error);
}

TEST(RationalBlend, EndsAndMiddle) {
  for (double l : {0.2, 0.5, 0.8}) {
    for (int n : {0, 1, 3}) {
      EXPECT_DOUBLE_EQ(RationalBlend(0, l, n), 1.0);
      EXPECT_DOUBLE_EQ(RationalBlend(1, l, n), 0.0);
      EXPECT_NEAR(RationalBlend(0.5, l, n), l, 1e-12);
      for (double t = 0.05; t < 1; t += 0.05) {
        EXPECT_LT(RationalBlend(t, l, n), RationalBlend(t - 0.05, l, n));
      }
    }
  }
}

// Constructed takes: each phone a key shape in a 5-D subspace of the 30-D lip space; between two
// phone middles every frame is Fs(t) Ks + Fe(t) Ke with the known curves Fs = 1 - s(t),
// Fe = s(t), s the smoothstep 3t^2 - 2t^3.
std::vector<LipTake> ConstructedTakes(int count, uint64_t seed,
                                      std::map<std::string, Eigen::VectorXd>* keys_out) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  const std::vector<std::string> phones = {"AA", "B", "IY", "M", "S", "UW"};
  Eigen::MatrixXd basis(30, 5);
  for (Eigen::Index i = 0; i < basis.size(); ++i) basis.data()[i] = g(rng);
  std::map<std::string, Eigen::VectorXd> keys;
  for (const auto& p : phones) {
    Eigen::VectorXd z(5);
    for (int i = 0; i < 5; ++i) z(i) = g(rng) * 4;
    keys[p] = basis * z + Eigen::VectorXd::Constant(30, 50.0);
  }
  if (keys_out) *keys_out = keys;
  std::vector<LipTake> takes;
  std::uniform_int_distribution<size_t> pick(0, phones.size() - 1);
  // Durations of an even number of frames: every phone middle falls on a frame, so the phoneme
  // samples are exactly the key shapes.
  std::uniform_int_distribution<int> dur_frames(4, 12);
  for (int k = 0; k < count; ++k) {
    LipTake t;
    t.name = "t" + std::to_string(k);
    t.rate_hz = 120;
    double time = 0;
    for (int i = 0; i < 12; ++i) {
      std::string p = phones[pick(rng)];
      while (!t.phones.empty() && t.phones.back().label == p) p = phones[pick(rng)];
      const double d = 2 * dur_frames(rng) / 120.0;
      t.phones.push_back({time, time + d, p});
      time += d;
    }
    const int frames = static_cast<int>(time * 120) + 1;
    t.frames.resize(30, frames);
    t.valid.assign(static_cast<size_t>(frames), true);
    for (int f = 0; f < frames; ++f) {
      const double tf = f / 120.0;
      size_t i = 0;
      while (i + 2 < t.phones.size() &&
             tf > (t.phones[i + 1].start_s + t.phones[i + 1].end_s) / 2) {
        ++i;
      }
      const double m0 = (t.phones[i].start_s + t.phones[i].end_s) / 2;
      const double m1 = (t.phones[i + 1].start_s + t.phones[i + 1].end_s) / 2;
      const double u = std::clamp((tf - m0) / (m1 - m0), 0.0, 1.0);
      const double s = 3 * u * u - 2 * u * u * u;
      t.frames.col(f) = (1 - s) * keys[t.phones[i].label] + s * keys[t.phones[i + 1].label];
    }
    takes.push_back(std::move(t));
  }
  return takes;
}

TEST(Coarticulation, RecoversKnownWeightCurves) {
  auto takes = ConstructedTakes(40, 5, nullptr);
  CoartOptions o;
  o.degree = 3;
  o.lambda = 0;
  CoarticulationModel m = LearnCoarticulation(takes, o);
  m.min_instances_diphone = 1;
  EXPECT_GT(m.pca.explained(), 1 - 1e-9);  // the data lie in 5 dimensions
  int checked = 0;
  for (const auto& [key, c] : m.diphones) {
    if (c.instances < 3) continue;
    for (double t = 0; t <= 1.0001; t += 0.05) {
      const double s = 3 * t * t - 2 * t * t * t;
      EXPECT_NEAR(c.Weight(0, t), 1 - s, 2e-3) << key << " t=" << t;
      EXPECT_NEAR(c.Weight(1, t), s, 2e-3) << key << " t=" << t;
    }
    EXPECT_LT(c.frame_rmse, 1e-6) << key;
    ++checked;
  }
  EXPECT_GT(checked, 10);
  // The degree chosen by cross-validation on this data is the true one (or higher, equally good).
  const CoarticulationModel chosen = LearnCoarticulation(takes, CoartOptions{});
  EXPECT_GE(chosen.selection.chosen_degree, 3);
  // Held-out constructed takes: the learned curves reproduce them; linear cannot.
  // Held-out takes with the same key shapes: the same seed, more takes, the last five unseen.
  auto more = ConstructedTakes(45, 5, nullptr);
  std::vector<LipTake> held(more.end() - 5, more.end());
  // These takes were made by diphone curves alone, which a cubic triphone curve cannot follow
  // across its middle phone: the diphone path of Algorithm 1 is what must be exact here.
  CoarticulationModel diphones_only = m;
  diphones_only.triphones.clear();
  const auto e = EvaluateReconstruction(diphones_only, held);
  EXPECT_GT(e.frames, 200);
  EXPECT_EQ(e.stats.cosine, 0);
  EXPECT_LT(e.learned_mm, 0.05 * e.linear_mm + 1e-6) << e.learned_mm << " vs " << e.linear_mm;
}

TEST(Coarticulation, ModelFileRoundTripsAndBadFilesNameTheField) {
  auto takes = ConstructedTakes(20, 8, nullptr);
  CoarticulationModel m = LearnCoarticulation(takes, CoartOptions{});
  m.lip_markers = DefaultLipMarkers();
  ScratchDir dir;
  m.Write(dir.path() / "coart.json");
  const CoarticulationModel r = CoarticulationModel::Read(dir.path() / "coart.json");
  EXPECT_EQ(r.diphones.size(), m.diphones.size());
  EXPECT_EQ(r.triphones.size(), m.triphones.size());
  const auto& t = takes[0];
  std::vector<Eigen::VectorXd> keys;
  for (const auto& p : t.phones) keys.push_back(m.samples.at(p.label).mean);
  std::vector<double> times;
  for (int f = 0; f < t.frames.cols(); ++f) times.push_back(f / t.rate_hz);
  EXPECT_TRUE(
      m.Synthesize(t.phones, keys, times).isApprox(r.Synthesize(t.phones, keys, times), 1e-9));
  std::string text = facemo::testing::ReadFileBytes(dir.path() / "coart.json");
  text.replace(text.find("\"degree\": "), 11, "\"degree\": \"x\"");
  std::ofstream(dir.path() / "bad.json") << text;
  try {
    CoarticulationModel::Read(dir.path() / "bad.json");
    FAIL();
  } catch (const Error& e) {
    const std::string msg = FormatErrorChain(e);
    EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find("degree"), std::string::npos) << msg;
  }
}

// Real motion: lip sensors of EMA recordings as the lip markers (one take each).
TEST(Coarticulation, RealEmaRecordingsGiveModels) {
  FACEMO_REQUIRE_SHARED(haskins, "ema/haskins-f01/F01_B01_S01_R01_N.ema.csv");
  FACEMO_REQUIRE_SHARED(mocha, "ema/mocha-fsew0/fsew0_001.ema");
  FACEMO_REQUIRE_SHARED(xrmb, "ema/xrmb-jw11/jw11_tp005.txy");
  struct Case {
    std::filesystem::path source;
    std::vector<std::string> lips;
    size_t min_diphones;
  };
  // Measured: Haskins 27 diphones / 96.2 % kept, MOCHA 16 / 99.3 %, XRMB "sa" x 9: 3 / 99.99 %.
  for (const Case& c : {Case{haskins, {"UL", "LL", "LCL", "JAW"}, 20},
                        Case{mocha, {"UL", "LL", "JAW"}, 12}, Case{xrmb, {"UL", "LL", "JAW"}, 3}}) {
    ScratchDir dir;
    ingest::ImportOptions io;
    io.source = c.source;
    auto imported = ingest::Import(io);
    ingest::WriteImportedTake(dir.path() / "take", imported);
    const LipTake take = ReadLipTake(dir.path() / "take", c.lips);
    CoarticulationModel m = LearnCoarticulation({take}, CoartOptions{});
    // One take: most models rest on one segment; use them all to check they were fitted.
    m.min_instances_diphone = m.min_instances_triphone = 1;
    EXPECT_GE(m.diphones.size(), c.min_diphones) << c.source;
    EXPECT_GT(m.pca.explained(), 0.9) << c.source;
    for (const auto& [k, d] : m.diphones) {
      for (const auto& coef : d.coefficients) EXPECT_TRUE(coef.allFinite()) << k;
    }
    // The model reproduces its own take better than linear interpolation does.
    const auto e = EvaluateReconstruction(m, {take});
    EXPECT_LT(e.learned_coeff, e.linear_coeff) << c.source;
  }
}

TEST(ExpressionSpace, WarpFollowsThePhonesAndSkipsAVariant) {
  // Neutral: sil A B C sil; expressive: the same phones twice as long, B read as "B X".
  const std::vector<TimedLabel> n = {
      {0, 0.1, "sil"}, {0.1, 0.2, "AA"}, {0.2, 0.3, "B"}, {0.3, 0.4, "IY"}, {0.4, 0.5, "sil"}};
  const std::vector<TimedLabel> e = {{0, 0.2, "sil"}, {0.2, 0.4, "AA"}, {0.4, 0.5, "B"},
                                     {0.5, 0.6, "M"}, {0.6, 0.8, "IY"}, {0.8, 1.0, "sil"}};
  const auto t = WarpTimes(n, e, 100, 51, 0.5, 1.0);
  EXPECT_NEAR(t[10], 0.2, 1e-9);  // start of AA
  EXPECT_NEAR(t[15], 0.3, 1e-9);  // middle of AA
  EXPECT_NEAR(t[20], 0.4, 1e-9);  // start of B
  // M has no partner: the neutral boundary B|IY maps to B's end, and IY stretches over M and IY.
  EXPECT_NEAR(t[30], 0.5, 1e-9);
  EXPECT_NEAR(t[35], 0.65, 1e-9);
  EXPECT_NEAR(t[50], 1.0, 1e-9);
  for (size_t i = 1; i < t.size(); ++i) EXPECT_GT(t[i], t[i - 1]);
  EXPECT_THROW(WarpTimes(n, {{0, 0.5, "S"}, {0.5, 1.0, "T"}}, 100, 51, 0.5, 1.0), Error);
}

// A constructed articulator of two coordinates: coordinate 0 is closed (0 mm) at P and B with
// 0.1 mm spread and wanders freely (2 mm spread around 4 mm) elsewhere; coordinate 1 is held at
// 6 mm for IY and wanders around 0 elsewhere. The trajectory is the targets smoothed by a
// second-order critically damped response (the articulators' inertia), sampled at 100 Hz.
std::vector<LipTake> CriticalTakes(int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  const std::vector<std::string> phones = {"P", "AA", "S", "IY", "B", "T"};
  std::uniform_int_distribution<size_t> pick(0, phones.size() - 1);
  std::uniform_real_distribution<double> dur(0.06, 0.16);
  std::vector<LipTake> takes;
  for (int k = 0; k < count; ++k) {
    LipTake t;
    t.name = "c" + std::to_string(k);
    t.rate_hz = 100;
    double time = 0;
    std::vector<Eigen::Vector2d> targets;
    t.phones.push_back({0, 0.2, "sil"});
    targets.push_back({4, 0});
    time = 0.2;
    for (int i = 0; i < 14; ++i) {
      std::string p = phones[pick(rng)];
      while (t.phones.back().label == p) p = phones[pick(rng)];
      const double d = dur(rng);
      t.phones.push_back({time, time + d, p});
      time += d;
      const bool closed = p == "P" || p == "B";
      targets.push_back(
          {closed ? 0.1 * g(rng) : 4 + 2 * g(rng), p == "IY" ? 6 + 0.1 * g(rng) : 2 * g(rng)});
    }
    t.phones.push_back({time, time + 0.2, "sil"});
    targets.push_back({4, 0});
    time += 0.2;
    const int frames = static_cast<int>(time * 100);
    t.frames.resize(2, frames);
    t.valid.assign(static_cast<size_t>(frames), true);
    Eigen::Vector2d x = targets.front(), v = Eigen::Vector2d::Zero();
    const double omega = 60, h = 1e-3;  // rad/s; 1 ms integration steps
    size_t i = 0;
    for (int f = 0; f < frames; ++f) {
      for (int step = 0; step < 10; ++step) {
        const double tt = f / 100.0 + step * h;
        while (i + 1 < t.phones.size() && tt >= t.phones[i].end_s) ++i;
        const Eigen::Vector2d a = omega * omega * (targets[i] - x) - 2 * omega * v;
        v += h * a;
        x += h * v;
      }
      t.frames.col(f) = x;
    }
    takes.push_back(std::move(t));
  }
  return takes;
}

// Squared errors over a test take's frames from its first to its last phone middle: of a model's
// trajectories `y`, and of the classical answer, the linear join of the training takes'
// phone-middle means (`keys`).
struct JoinErrors {
  double model = 0, linear = 0, frames = 0;
};
void AddJoinErrors(const KeyShapes& keys, const LipTake& t, const Eigen::MatrixXd& y,
                   JoinErrors* e) {
  std::vector<double> mid;
  for (const auto& p : t.phones) mid.push_back(PhoneMiddle(p));
  const std::vector<double> times = FrameTimes(t);
  for (Eigen::Index f = 0; f < y.cols(); ++f) {
    if (times[f] < mid.front() || times[f] > mid.back()) continue;
    const size_t i = std::min<size_t>(
        std::upper_bound(mid.begin(), mid.end(), times[f]) - mid.begin() - 1, mid.size() - 2);
    const double u = (times[f] - mid[i]) / (mid[i + 1] - mid[i]);
    const Eigen::VectorXd linear =
        (1 - u) * keys.at(t.phones[i].label) + u * keys.at(t.phones[i + 1].label);
    e->model += (y.col(f) - t.frames.col(f)).squaredNorm();
    e->linear += (linear - t.frames.col(f)).squaredNorm();
    ++e->frames;
  }
}

TEST(Trajectory, HoldsCriticalCoordinatesLetsTheOthersFloatAndRoundTrips) {
  const auto train = CriticalTakes(40, 21), test = CriticalTakes(8, 22);
  const TrajectoryModel m = LearnTrajectoryModel(train, TrajectoryOptions{});
  // The classical answer on the same data: each phone's mean frame at its middle, joined linearly.
  const KeyShapes keys = PhoneMiddleKeyShapes(train);
  JoinErrors e;
  double closure_model = 0, closure_rec = 0, closures = 0;
  for (const auto& t : test) {
    const Eigen::MatrixXd y = m.Synthesize(t.phones, FrameTimes(t));
    ASSERT_EQ(y.cols(), t.frames.cols());
    AddJoinErrors(keys, t, y, &e);
    for (const auto& p : t.phones) {
      if (p.label != "P" && p.label != "B") continue;
      const auto f = static_cast<Eigen::Index>(NearestFrame(t, PhoneMiddle(p)));
      closure_model += y(0, f) * y(0, f);
      closure_rec += t.frames(0, f) * t.frames(0, f);
      ++closures;
    }
  }
  ASSERT_GT(closures, 10);
  // Measured: RMS aperture at the P/B middles 0.41 mm (the recording 0.47: inertia keeps short
  // closures from reaching 0); whole trajectory 2.18 mm against 2.32 for the linear join (most of
  // either is the floating coordinates' random targets, which no model can predict).
  EXPECT_LT(std::sqrt(closure_model / closures), std::sqrt(closure_rec / closures) + 0.2);
  EXPECT_LT(std::sqrt(e.model / e.frames), 0.97 * std::sqrt(e.linear / e.frames));
  // The file keeps every statistic.
  const TrajectoryModel back = TrajectoryModel::FromJson(m.ToJson(), "t.json");
  std::vector<double> times;
  for (int f = 0; f < 100; ++f) times.push_back(f / 100.0);
  EXPECT_TRUE(
      back.Synthesize(test[0].phones, times).isApprox(m.Synthesize(test[0].phones, times), 1e-12));
  nlohmann::json bad = m.ToJson();
  bad["states"] = 0;
  try {
    TrajectoryModel::FromJson(bad, "bad.json");
    FAIL() << "states 0 accepted";
  } catch (const Error& error) {
    EXPECT_NE(FormatErrorChain(error).find("states"), std::string::npos) << FormatErrorChain(error);
  }
}

// Takes of a lip that moves towards each phone's target with the inertia of a critically damped
// second-order system (time constant 30 ms): phones of `min_s` to `max_s`, labels at random from
// four with targets 0, 4, 8, 12 mm, so that short phones undershoot their targets.
std::vector<LipTake> InertialTakes(int takes, double min_s, double max_s, uint64_t seed) {
  const std::map<std::string, double> target = {{"M", 0}, {"IY", 4}, {"EH", 8}, {"AA", 12}};
  const std::vector<std::string> labels = {"M", "IY", "EH", "AA"};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> duration(min_s, max_s);
  std::uniform_int_distribution<int> pick(0, 3);
  std::vector<LipTake> out;
  for (int k = 0; k < takes; ++k) {
    LipTake t;
    t.rate_hz = 100;
    double time = 0;
    for (int i = 0; i < 30; ++i) {
      const double d = duration(rng);
      t.phones.push_back({time, time + d, labels[static_cast<size_t>(pick(rng))]});
      time += d;
    }
    const int frames = static_cast<int>(time * 100);
    t.frames = Eigen::MatrixXd::Zero(3, frames);
    t.valid.assign(static_cast<size_t>(frames), true);
    // x'' = (u - x) / tau^2 - 2 x' / tau, integrated at 1 kHz from rest at the first target.
    const double tau = 0.03, dt = 0.001;
    double x = target.at(t.phones[0].label), v = 0;
    size_t phone = 0;
    for (int step = 0; step < frames * 10; ++step) {
      const double now = step * dt;
      while (phone + 1 < t.phones.size() && t.phones[phone].end_s <= now) ++phone;
      const double u = target.at(t.phones[phone].label);
      v += dt * ((u - x) / (tau * tau) - 2 * v / tau);
      x += dt * v;
      if (step % 10 == 0) {
        const int f = step / 10;
        t.frames(0, f) = 0.2 * std::sin(0.37 * f);  // a little motion the phones do not explain
        t.frames(1, f) = x;
        t.frames(2, f) = -0.4 * x + 0.2 * std::cos(0.23 * f);
      }
    }
    out.push_back(std::move(t));
  }
  return out;
}

TEST(Trajectory, MinimumGenerationErrorTargetsCarryFastSpeechToSlowSpeech) {
  // Learned from fast speech (phones of 60 to 90 ms, which the inertia keeps from their targets),
  // scored on slow speech (200 to 260 ms, which reaches them).
  const auto fast = InertialTakes(6, 0.06, 0.09, 31), slow = InertialTakes(2, 0.2, 0.26, 32);
  TrajectoryOptions o;
  const TrajectoryModel ml = LearnTrajectoryModel(fast, o);
  o.mge_ridge = 0.3;
  const TrajectoryModel mge = LearnTrajectoryModel(fast, o);
  auto rmse = [&](const TrajectoryModel& m, const std::vector<LipTake>& takes) {
    double sq = 0, n = 0;
    for (const auto& t : takes) {
      const Eigen::MatrixXd y = m.Synthesize(t.phones, FrameTimes(t));
      sq += (y - t.frames).squaredNorm(), n += static_cast<double>(t.frames.cols());
    }
    return std::sqrt(sq / n);
  };
  const double ml_slow = rmse(ml, slow), mge_slow = rmse(mge, slow);
  // The targets the frames' means give are those fast speech reached; the corrected ones lie
  // beyond them, where slow speech arrives. Measured: 2.40 mm against 2.73 on the slow takes (the
  // rest is the transitions, learned at the fast rate), 0.53 against 0.69 on the training takes.
  EXPECT_LT(mge_slow, 0.93 * ml_slow);
  EXPECT_LT(rmse(mge, fast), 0.85 * rmse(ml, fast));
  // The corrections are kept in the file.
  const TrajectoryModel back = TrajectoryModel::FromJson(mge.ToJson(), "t.json");
  EXPECT_TRUE(back.Synthesize(slow[0].phones, FrameTimes(slow[0]))
                  .isApprox(mge.Synthesize(slow[0].phones, FrameTimes(slow[0])), 1e-12));
  EXPECT_EQ(back.static_correction.size(), 4u);
}

TEST(Window, RecoversTheWindowThatMadeItsDataAndBeatsTheLinearJoin) {
  // 1. Ground truth of its own family: trajectories made by a window model with random weights
  // are linear in the features, so a lightly penalised fit predicts held-out takes exactly.
  auto train = CriticalTakes(30, 31), test = CriticalTakes(5, 32);
  WindowModel truth = LearnWindowModel(train, WindowOptions{});  // for its vocabulary and sizes
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (Eigen::Index i = 0; i < truth.weights.size(); ++i) truth.weights.data()[i] = g(rng);
  auto remake = [&](std::vector<LipTake>& takes) {
    for (auto& t : takes) t.frames = truth.Synthesize(t.phones, FrameTimes(t));
  };
  auto made_train = train, made_test = test;
  remake(made_train), remake(made_test);
  WindowOptions light;
  light.ridge = 1e-6;
  const WindowModel fit = LearnWindowModel(made_train, light);
  double worst = 0;
  for (const auto& t : made_test) {
    const Eigen::MatrixXd y = fit.Synthesize(t.phones, FrameTimes(t));
    worst = std::max(worst, (y - t.frames).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-3);  // of trajectories of several units
  // 2. On task-dynamics data (not its family), better than the linear join of phone-middle means.
  const WindowModel m = LearnWindowModel(train, WindowOptions{});
  const KeyShapes keys = PhoneMiddleKeyShapes(train);
  JoinErrors e;
  for (const auto& t : test) AddJoinErrors(keys, t, m.Synthesize(t.phones, FrameTimes(t)), &e);
  EXPECT_LT(e.model, 0.9 * e.linear);
  // 3. Several ridges from one pass equal separate fits; the file round-trips; bad fields named.
  const auto both = LearnWindowModels(train, WindowOptions{}, {10.0, 100.0});
  EXPECT_TRUE(both[1].weights.isApprox(m.weights, 1e-9));
  const WindowModel back = WindowModel::FromJson(m.ToJson(), "w.json");
  std::vector<double> times;
  for (int f = 0; f < 100; ++f) times.push_back(f / 100.0);
  EXPECT_TRUE(
      back.Synthesize(test[0].phones, times).isApprox(m.Synthesize(test[0].phones, times), 1e-12));
  nlohmann::json bad = m.ToJson();
  bad["weights"].erase(0);
  try {
    WindowModel::FromJson(bad, "bad.json");
    FAIL() << "a short weights table accepted";
  } catch (const Error& error) {
    EXPECT_NE(FormatErrorChain(error).find("weights"), std::string::npos)
        << FormatErrorChain(error);
  }
}

TEST(Fusion, MovesFromTheWindowToTheTrajectoryModelWithKappaAndRoundTrips) {
  // The product of experts: kappa -> 0 is the window model's prediction (smoothed by the
  // trajectory model's dynamics), kappa -> infinity the trajectory model alone; in between the
  // error stays within the two (the gain over both is measured on the performer: docs/eval.md).
  const auto train = CriticalTakes(40, 21), test = CriticalTakes(8, 22);
  const TrajectoryModel t = LearnTrajectoryModel(train, TrajectoryOptions{});
  const WindowModel w = LearnWindowModel(train, WindowOptions{});
  const FusionModel f = FuseModels(train, t, w, 1.0);
  ASSERT_EQ(f.window_variance.size(), 2);
  const FusionModel tight = FuseModels(train, t, w, 1e-6), loose = FuseModels(train, t, w, 1e6);
  double sq_t = 0, sq_w = 0, sq_f = 0, gap_tight = 0, gap_loose = 0;
  for (const auto& take : test) {
    const std::vector<double> times = FrameTimes(take);
    const Eigen::MatrixXd yt = t.Synthesize(take.phones, times);
    const Eigen::MatrixXd yw = w.Synthesize(take.phones, times);
    sq_t += (yt - take.frames).squaredNorm();
    sq_w += (yw - take.frames).squaredNorm();
    sq_f += (f.Synthesize(take.phones, times) - take.frames).squaredNorm();
    gap_tight =
        std::max(gap_tight, (tight.Synthesize(take.phones, times) - yw).cwiseAbs().maxCoeff());
    gap_loose =
        std::max(gap_loose, (loose.Synthesize(take.phones, times) - yt).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(gap_tight, 0.05);  // mm, of trajectories of several mm
  EXPECT_LT(gap_loose, 0.05);
  EXPECT_LE(sq_f, std::max(sq_t, sq_w));
  std::vector<double> times;
  for (int k = 0; k < 100; ++k) times.push_back(k / 100.0);
  const FusionModel back = FusionModel::FromJson(f.ToJson(), "f.json");
  EXPECT_TRUE(
      back.Synthesize(test[0].phones, times).isApprox(f.Synthesize(test[0].phones, times), 1e-12));
  nlohmann::json bad = f.ToJson();
  bad["kappa"] = -1;
  EXPECT_THROW(FusionModel::FromJson(bad, "bad.json"), Error);
}

TEST(Selection, ScoresVelocityOverTenMillisecondsWhateverTheRate) {
  // One sensor at 500 Hz (MOCHA's rate) moving slowly, its recording with +-0.1 mm of
  // alternating sensor noise; synthesised: the motion without the noise, plus a drift of 10 mm/s.
  LipTake truth;
  truth.rate_hz = 500;
  const int n = 500;
  truth.frames = Eigen::MatrixXd::Zero(3, n);
  truth.valid.assign(n, true);
  truth.phones = {{0.0, 0.5, "AA"}, {0.5, 1.0, "M"}};  // scored from 0.25 s to 0.75 s
  Eigen::MatrixXd y = truth.frames;
  for (int f = 0; f < n; ++f) {
    const double t = f / 500.0, motion = 5 * std::sin(2 * M_PI * t);
    truth.frames(1, f) = motion + (f % 2 ? 0.1 : -0.1);
    y(1, f) = motion + 10 * t;
  }
  const SpanError e = SpanSquaredError(truth, y);
  EXPECT_EQ(e.frames, 251);
  // Over 5 frames (10 ms) the noise's difference is 0.2 mm, 20 mm/s, beside the drift's 10 mm/s
  // (frame to frame it would be 100 mm/s and hide the drift).
  EXPECT_EQ(e.velocity_pairs, 246);
  EXPECT_NEAR(std::sqrt(e.velocity_sq / e.velocity_pairs), std::sqrt(20.0 * 20 + 10 * 10), 1e-6);
  // Positions: noise 0.1 mm and the drift 10 mm/s x t, RMS over the span.
  double sq = 0;
  for (int f = 125; f <= 375; ++f) sq += std::pow(10 * f / 500.0 + (f % 2 ? -0.1 : 0.1), 2);
  EXPECT_NEAR(e.position_sq, sq, 1e-9);
}

TEST(Rbf, LearnsASmoothMappingAndReadsThePairsFolder) {
  // 60 pairs in 8-D; weights a smooth function of the coefficients, in [0, 1].
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g;
  auto truth = [](const Eigen::VectorXd& x) {
    Eigen::Vector3d w;
    w(0) = 1 / (1 + std::exp(-x(0)));
    w(1) = std::exp(-0.5 * (x(1) * x(1) + x(2) * x(2)));
    w(2) = 0.5 + 0.4 * std::tanh(x(3) - 0.5 * x(0));
    return w;
  };
  const int n = 60;
  Eigen::MatrixXd x(8, n), y(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 8; ++k) x(k, i) = g(rng) * (k < 4 ? 1.0 : 0.1);
    y.row(i) = truth(x.col(i)).transpose();
  }
  const RbfModel m = FitRbf(x, y);
  // Leave-one-out against the mean of the others (about 0.2 here).
  double sq_mean = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd others = (y.colwise().sum() - y.row(i)).transpose() / (n - 1);
    sq_mean += (others - y.row(i).transpose()).squaredNorm();
  }
  const double mean_rmse = std::sqrt(sq_mean / (3 * n));
  EXPECT_LT(m.loo_rmse, 0.5 * mean_rmse) << m.loo_rmse << " vs " << mean_rmse;
  // New points.
  double sq = 0;
  for (int t = 0; t < 100; ++t) {
    Eigen::VectorXd p(8);
    for (int k = 0; k < 8; ++k) p(k) = g(rng) * (k < 4 ? 0.7 : 0.1);
    const Eigen::VectorXd w = m.PredictCoefficients(p);
    EXPECT_GE(w.minCoeff(), 0.0);
    EXPECT_LE(w.maxCoeff(), 1.0);
    sq += (w - truth(p)).squaredNorm();
  }
  EXPECT_LT(std::sqrt(sq / 300), 0.08);
  // A pairs folder on disk: pairs.json and the artist's weights.csv.
  ScratchDir dir;
  nlohmann::json pj;
  pj["format"] = "facemo-pairs";
  pj["version"] = 1;
  pj["markers"] = {"A", "B", "C"};
  pj["blendshapes"] = {"jawOpen", "mouthClose", "smile"};
  std::vector<double> mean(9, 1.0);
  pj["pca"] = {{"mean_mm", mean}, {"components", nlohmann::json::array()}};
  for (int k = 0; k < 8; ++k) {
    std::vector<double> c(9, 0.0);
    c[k] = 1;
    pj["pca"]["components"].push_back(c);
  }
  std::string csv = "pair_id,image,jawOpen,mouthClose,smile\n";
  for (int i = 0; i < n; ++i) {
    const std::string id = "p" + std::to_string(i);
    pj["pairs"].push_back(
        {{"id", id}, {"pca", std::vector<double>(x.col(i).data(), x.col(i).data() + 8)}});
    csv += id + ",images/" + id + ".png," + std::to_string(y(i, 0)) + "," +
           std::to_string(y(i, 1)) + "," + std::to_string(y(i, 2)) + "\n";
  }
  std::ofstream(dir.path() / "pairs.json") << pj.dump();
  std::ofstream(dir.path() / "weights.csv") << csv;
  const PairsData pd = ReadPairs(dir.path());
  EXPECT_EQ(pd.ids.size(), 60u);
  EXPECT_NEAR(pd.outputs(5, 1), y(5, 1), 1e-6);
  auto r = facemo::testing::RunFacemo(
      "learn", {"rbf", dir.path().string(), "-o", (dir.path() / "m").string(), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const RbfModel back = RbfModel::Read(dir.path() / "m/rbf.json");
  const Eigen::VectorXd probe = x.col(7) * 0.9;
  EXPECT_TRUE(back.PredictCoefficients(probe).isApprox(
      FitRbf(pd.inputs, pd.outputs).PredictCoefficients(probe), 1e-9));
  // An empty weight cell names the row and the column.
  std::ofstream(dir.path() / "weights.csv")
      << "pair_id,image,jawOpen,mouthClose,smile\np0,i.png,0.5,,0.1\n";
  r = facemo::testing::RunFacemo("learn",
                                 {"rbf", dir.path().string(), "-o", (dir.path() / "m2").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("row 2 column mouthClose"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "m2"));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "m2.partial"));
}

}  // namespace
}  // namespace facemo::learn

namespace facemo::learn {
namespace {

// Takes of two lip sensors (UL, LL; x, y forward, z up): the lower lip moves towards each
// phone's aperture with a critically damped second-order system (time constant 30 ms), phones
// of `min_s` to `max_s`; at P, B and M the target is the speaker's closure (9 mm between the
// markers on the vermilion, not 0), which long phones reach and short ones undershoot.
std::vector<LipTake> ClosureTakes(int takes, double min_s, double max_s, uint64_t seed,
                                  bool bilabials = true) {
  const std::map<std::string, double> aperture = {{"M", 9},   {"P", 9},   {"B", 9}, {"IY", 13},
                                                  {"EH", 17}, {"AA", 21}, {"F", 11}};
  const std::vector<std::string> labels =
      bilabials ? std::vector<std::string>{"M", "IY", "P", "EH", "B", "AA"}
                : std::vector<std::string>{"F", "IY", "EH", "AA"};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> duration(min_s, max_s);
  std::uniform_int_distribution<size_t> pick(0, labels.size() - 1);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<LipTake> out;
  for (int k = 0; k < takes; ++k) {
    LipTake t;
    t.rate_hz = 100;
    double time = 0;
    for (int i = 0; i < 24; ++i) {
      const double d = duration(rng);
      t.phones.push_back({time, time + d, labels[pick(rng)]});
      time += d;
    }
    const int frames = static_cast<int>(time * 100);
    t.frames = Eigen::MatrixXd::Zero(6, frames);
    t.valid.assign(static_cast<size_t>(frames), true);
    const double tau = 0.03, dt = 0.001;
    double x = aperture.at(t.phones[0].label), v = 0;
    size_t phone = 0;
    for (int step = 0; step < frames * 10; ++step) {
      while (phone + 1 < t.phones.size() && t.phones[phone].end_s <= step * dt) ++phone;
      v += dt * ((aperture.at(t.phones[phone].label) - x) / (tau * tau) - 2 * v / tau);
      x += dt * v;
      if (step % 10) continue;
      const int f = step / 10;
      t.frames.col(f) << 0, 10 + noise(rng), 4 + 0.3 * x + noise(rng),  // UL rises a little
          0, 9 + 0.1 * x + noise(rng), 4 - 0.7 * x + noise(rng);        // LL does the opening
    }
    out.push_back(std::move(t));
  }
  return out;
}

TEST(Pentadiagonal, InverseDiagonalIsTheDenseInverses) {
  const Eigen::Index n = 40;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    a(i, i) = 6 + u(rng);
    if (i >= 1) a(i, i - 1) = a(i - 1, i) = u(rng);
    if (i >= 2) a(i, i - 2) = a(i - 2, i) = u(rng);
  }
  Pentadiagonal ldl;  // the bands as Factor wants them: a1(i) = A(i, i-1), a2(i) = A(i, i-2)
  Eigen::VectorXd a1 = Eigen::VectorXd::Zero(n), a2 = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 1; i < n; ++i) a1(i) = a(i, i - 1);
  for (Eigen::Index i = 2; i < n; ++i) a2(i) = a(i, i - 2);
  ASSERT_TRUE(ldl.Factor(a.diagonal(), a1, a2));
  EXPECT_LT((ldl.InverseDiagonal() - a.inverse().diagonal()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(LipContacts, LearnedFromTheClosuresAndMetInsideEveryGeneration) {
  const LipLandmarks lips = LipLandmarks::Of({"UL", "LL"}, 2, PhoneSet::kArpabet);
  // Learned from slow speech, whose closures reach the speaker's 9 mm.
  const auto slow = ClosureTakes(20, 0.18, 0.26, 41);
  std::string warning;
  const ContactModel c = LearnContactModel(slow, lips, {}, &warning);
  EXPECT_TRUE(warning.empty());
  EXPECT_EQ(c.source, "bilabials");
  EXPECT_GT(c.bilabials, 100);
  EXPECT_NEAR(c.gap_mm, 9.0, 0.1);  // the markers' gap when the lips meet, not 0
  EXPECT_GT(c.direction.z(), 0.99);
  EXPECT_GT(c.closed_mm, c.gap_mm);
  EXPECT_LT(c.closed_mm, c.gap_mm + 2.0);  // closures after an open vowel stop short
  // The models learned from fast speech undershoot the closures of held-out fast sentences; with
  // the contacts every middle meets the speaker's closure, and what changes is smooth.
  const auto fast = ClosureTakes(30, 0.05, 0.09, 42), test = ClosureTakes(4, 0.05, 0.09, 43);
  const TrajectoryModel trajectory = LearnTrajectoryModel(fast, TrajectoryOptions{});
  const WindowModel window = LearnWindowModel(fast, WindowOptions{});
  const KeyShapes keys = PhoneMiddleKeyShapes(fast);
  for (int model = 0; model < 2; ++model) {
    SCOPED_TRACE(model ? "window (a correction after it)" : "trajectory (inside the solve)");
    double before = 0, after = 0, middles = 0, smooth = 0;
    for (const auto& t : test) {
      const auto times = FrameTimes(t);
      const Eigen::MatrixXd y0 = model ? SynthesizeContext(window, t.phones, keys, times)
                                       : SynthesizeContext(trajectory, t.phones, keys, times);
      const Eigen::MatrixXd y1 = model ? SynthesizeContext(window, t.phones, keys, times, &c)
                                       : SynthesizeContext(trajectory, t.phones, keys, times, &c);
      for (const auto& p : t.phones) {
        if (!IsBilabial(p.label, PhoneSet::kArpabet)) continue;
        const auto f = static_cast<Eigen::Index>(NearestFrame(t, PhoneMiddle(p)));
        before = std::max(
            before, std::abs(c.direction.dot(y0.col(f).segment<3>(0) - y0.col(f).segment<3>(3)) -
                             c.gap_mm));
        after = std::max(
            after, std::abs(c.direction.dot(y1.col(f).segment<3>(0) - y1.col(f).segment<3>(3)) -
                            c.gap_mm));
        EXPECT_LE(c.Aperture(y1.col(f)), c.closed_mm);
        ++middles;
      }
      // No step: the change's frame-to-frame acceleration stays well under its size.
      const Eigen::MatrixXd change = y1 - y0;
      const Eigen::MatrixXd accel = change.rightCols(change.cols() - 2) -
                                    2 * change.middleCols(1, change.cols() - 2) +
                                    change.leftCols(change.cols() - 2);
      smooth = std::max(smooth, accel.cwiseAbs().maxCoeff() / change.cwiseAbs().maxCoeff());
    }
    ASSERT_GT(middles, 20);
    EXPECT_GT(before, 0.3);  // the test means something: without them the lips stay apart
    EXPECT_LT(after, 1e-3);
    EXPECT_LT(smooth, 0.5);  // a clamp at the middle frame alone would give 2
    std::printf(
        "largest closure error %.3f mm without the contacts, %.5f with; change's "
        "acceleration / size %.2f\n",
        before, after, smooth);
  }
  // The file keeps it; bad fields are named.
  const ContactModel back = ContactModel::FromJson(c.ToJson(), "c.json");
  EXPECT_EQ(back.ToJson(), c.ToJson());
  nlohmann::json bad = c.ToJson();
  bad["lower_sensor"] = 7;
  try {
    ContactModel::FromJson(bad, "bad.json");
    FAIL() << "a lower-lip sensor past the dimensions accepted";
  } catch (const Error& e) {
    EXPECT_NE(FormatErrorChain(e).find("lower_sensor"), std::string::npos) << FormatErrorChain(e);
  }
  // A speaker with no bilabial: the rest shape's gap, and a warning that says so.
  const ContactModel rest =
      LearnContactModel(ClosureTakes(3, 0.1, 0.2, 44, false), lips, {}, &warning);
  EXPECT_EQ(rest.source, "rest");
  EXPECT_NE(warning.find("no P, B or M"), std::string::npos);
  EXPECT_THROW(LearnContactModel(slow, LipLandmarks::Of({"A", "B"}, 2, PhoneSet::kArpabet)), Error);
}

// Beyond the closure: at F the lower lip rises onto the upper teeth, which are fixed in the head
// frame, so the speaker's labiodental shape is the lower lip's position there, learned from slow
// speech (which nearly reaches it: LL = (0, 9 + 0.1 x 11, 4 - 0.7 x 11) mm) and met at every F
// middle of held-out fast speech, which a model learned on fast speech undershoots.
TEST(LipContacts, TheLowerLipOnTheTeethAtEveryF) {
  const LipLandmarks lips = LipLandmarks::Of({"UL", "LL"}, 2, PhoneSet::kArpabet);
  const auto slow = ClosureTakes(20, 0.18, 0.26, 51, false);
  std::string warning;
  ContactOptions with_shapes;
  with_shapes.labiodental = with_shapes.rounding = true;
  const ContactModel c = LearnContactModel(slow, lips, with_shapes, &warning);
  ASSERT_EQ(c.shapes.size(), 1u);  // F only: the takes have no V, UW, W or OW
  const ShapeTarget& f = c.shapes.front();
  EXPECT_EQ(f.phone, "F");
  EXPECT_EQ(f.kind, "labiodental");
  EXPECT_GT(f.middles, 50);
  // Within 0.3 mm: at a slow phone's middle the damped lip is still a few percent short of the
  // target it left the last vowel for (0.2 mm lower here).
  EXPECT_LT((f.target - Eigen::Vector3d(0, 10.1, -3.7)).cwiseAbs().maxCoeff(), 0.3) << f.target;
  EXPECT_TRUE(LearnContactModel(slow, lips).shapes.empty());  // the closure alone by default
  const auto fast = ClosureTakes(30, 0.05, 0.09, 52, false),
             test = ClosureTakes(4, 0.05, 0.09, 53, false);
  const TrajectoryModel trajectory = LearnTrajectoryModel(fast, TrajectoryOptions{});
  const KeyShapes keys = PhoneMiddleKeyShapes(fast);
  double before = 0, after = 0;
  int middles = 0;
  for (const auto& t : test) {
    const auto times = FrameTimes(t);
    const Eigen::MatrixXd y0 = SynthesizeContext(trajectory, t.phones, keys, times);
    const Eigen::MatrixXd y1 = SynthesizeContext(trajectory, t.phones, keys, times, &c);
    for (const auto& p : t.phones) {
      if (p.label != "F") continue;
      const auto k = static_cast<Eigen::Index>(NearestFrame(t, PhoneMiddle(p)));
      before = std::max(before, (y0.col(k).segment<3>(3) - f.target).cwiseAbs().maxCoeff());
      after = std::max(after, (y1.col(k).segment<3>(3) - f.target).cwiseAbs().maxCoeff());
      ++middles;
    }
  }
  ASSERT_GT(middles, 10);
  EXPECT_GT(before, 0.3);
  EXPECT_LT(after, 1e-3);
  std::printf("lower lip at F: largest error %.3f mm without the shape, %.5f with\n", before,
              after);
  // The file keeps it; one written before the shapes has none; a bad kind is named.
  const ContactModel back = ContactModel::FromJson(c.ToJson(), "c.json");
  EXPECT_EQ(back.ToJson(), c.ToJson());
  nlohmann::json old = c.ToJson();
  old.erase("shapes");
  EXPECT_TRUE(ContactModel::FromJson(old, "old.json").shapes.empty());
  nlohmann::json bad = c.ToJson();
  bad["shapes"][0]["kind"] = "teeth";
  try {
    ContactModel::FromJson(bad, "bad.json");
    FAIL() << "an unknown shape kind accepted";
  } catch (const Error& e) {
    EXPECT_NE(FormatErrorChain(e).find("kind"), std::string::npos) << FormatErrorChain(e);
  }
}

}  // namespace
}  // namespace facemo::learn
