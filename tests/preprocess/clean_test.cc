// facemo-clean against the performer's truth: filled samples against the clean markers, spikes
// against the listed ones, and the automatic choice against every single method.
#include "preprocess/clean.h"

#include <cmath>
#include <cstdio>
#include <map>

#include <Eigen/Geometry>

#include "core/c3d.h"
#include "core/json_io.h"
#include "core/take.h"
#include "tests/support/testing.h"

namespace facemo::preprocess {
namespace {

struct Score {
  double sum_sq = 0;
  int64_t n = 0;
  int64_t unfilled = 0;
  double rms() const { return n ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0; }
};

TEST(CleanPerformer, FillsWithinStatedErrorAndAutoBeatsEverySingleMethod) {
  const std::filesystem::path session = FACEMO_TEST_SESSION;
  if (!std::filesystem::exists(session / "performer.json"))
    GTEST_SKIP() << "the performer session was not made (festival missing?)";
  // scores[M]: method M over the samples it filled; on_same[M]: auto over those same samples
  // (the rigid fill applies to rigid markers only, so each method is met on its own ground).
  std::map<std::string, Score> scores, on_same;
  int64_t spikes_true = 0, spikes_found = 0, spikes_false = 0;
  const FillMethod methods[] = {FillMethod::kAuto, FillMethod::kSpline, FillMethod::kRigid,
                                FillMethod::kPca};
  for (const auto& take : ListTakeFolders(session)) {
    const MarkerTrajectories recorded =
        ReadTakeFolder(take, {.verify_checksums = false, .read_audio = false}).markers;
    const MarkerTrajectories clean = ReadC3d(take / "truth" / "clean.c3d").points;
    const nlohmann::json defects = ReadJsonFile(take / "truth" / "defects.json");
    std::map<std::string, MarkerTrajectories> out;
    for (FillMethod method : methods) {
      MarkerTrajectories m = recorded;
      CleanOptions o;
      o.method = method;
      const CleanReport report = Clean(m, o);
      out[FillMethodName(method)] = m;
      if (method != FillMethod::kAuto) continue;
      for (const auto& sp : defects["spikes"]) {
        ++spikes_true;
        const size_t i = m.sample_index(sp["frame_index"], m.FindMarker(sp["marker"]));
        spikes_found += (m.flags[i] & kSampleSpike) != 0;
      }
      for (size_t i = 0; i < m.flags.size(); ++i) spikes_false += (m.flags[i] & kSampleSpike) != 0;
      // Only gaps longer than max_gap_frames stay (two of the performer's gaps can merge).
      for (const GapReport& g : report.gaps) {
        if (g.method == "none") {
          EXPECT_GT(g.frames, o.max_gap_frames) << g.marker << " at " << g.first_frame_index;
        } else if (g.first_frame_index > 0 && g.frames < 10) {
          EXPECT_FALSE(g.hidden_rms_mm.empty()) << g.marker << " at " << g.first_frame_index;
        }
      }
    }
    auto sq_error = [&](const MarkerTrajectories& m, size_t i) {
      double e = 0;
      for (int k = 0; k < 3; ++k)
        e += std::pow(m.positions_mm[3 * i + k] - clean.positions_mm[3 * i + k], 2);
      return e;
    };
    // Every sample the recording lacked: compare each fill with the truth.
    for (size_t i = 0; i < recorded.flags.size(); ++i) {
      if (SampleHasPosition(recorded.flags[i])) continue;
      for (const auto& [name, m] : out) {
        Score& s = scores[name];
        if (!SampleHasPosition(m.flags[i])) {
          ++s.unfilled;
          continue;
        }
        EXPECT_TRUE(m.flags[i] & (kSampleFilled | kSampleInterpolated));  // provenance kept
        EXPECT_TRUE(m.flags[i] & kSampleOccluded);
        s.sum_sq += sq_error(m, i);
        s.n += 3;
        Score& a = on_same[name];
        a.sum_sq += sq_error(out.at("auto"), i);
        a.n += 3;
      }
    }
  }
  spikes_false -= spikes_found;
  for (const auto& [name, s] : scores) {
    std::printf(
        "%-7s RMS %.4f mm per coordinate over %lld filled values (auto there: %.4f), %lld "
        "unfilled\n",
        name.c_str(), s.rms(), static_cast<long long>(s.n), on_same[name].rms(),
        static_cast<long long>(s.unfilled));
  }
  std::printf("spikes: %lld of %lld found, %lld false alarms\n",
              static_cast<long long>(spikes_found), static_cast<long long>(spikes_true),
              static_cast<long long>(spikes_false));
  // Gaps of 1-60 frames in speech: the stated error is 1.5 mm RMS per coordinate for auto.
  EXPECT_LT(scores["auto"].rms(), 1.5);
  EXPECT_EQ(scores["auto"].n, scores["pca"].n);  // both fill every gap up to max_gap_frames
  // The automatic choice beats every single method on the samples that method fills: by 2 % at
  // least (measured: 5-6 % against the low-rank fill here, 2.7 % on 48 other takes; far more
  // against the spline and the rigid fill).
  for (const char* single : {"spline", "rigid", "pca"}) {
    SCOPED_TRACE(single);
    ASSERT_GT(scores[single].n, 0);
    EXPECT_LT(on_same[single].rms(), 0.98 * scores[single].rms());
  }
  EXPECT_GE(spikes_found, spikes_true * 9 / 10);
  EXPECT_LE(spikes_false, spikes_true / 5 + 1);
}

TEST(Clean, LeavesLongGapsAndKeepsRigidMarkersRigid) {
  MarkerTrajectories m;
  m.labels = {"NOSE_TIP", "EYE_OUT_L", "EYE_OUT_R", "HEAD_C", "UL"};
  m.rate_hz = 120;
  m.Resize(200);
  const Eigen::Vector3d pts[5] = {
      {0, -5, 108}, {45, 35, 70}, {-45, 35, 70}, {0, 92, 82}, {0, -25, 100}};
  for (int64_t f = 0; f < 200; ++f) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() =
        Eigen::AngleAxisd(0.3 * std::sin(0.05 * static_cast<double>(f)), Eigen::Vector3d::UnitY())
            .toRotationMatrix();
    pose.translation() = Eigen::Vector3d(0, 0, 1650);
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector3d p =
          pose *
          (pts[k] + (k == 4 ? Eigen::Vector3d(0, 5 * std::sin(0.3 * static_cast<double>(f)), 0)
                            : Eigen::Vector3d::Zero()));
      m.set_position(f, k, p.cast<float>());
      m.flags[m.sample_index(f, k)] = 0;
    }
  }
  const MarkerTrajectories truth = m;
  for (int64_t f = 50; f < 90; ++f)
    m.flags[m.sample_index(f, 3)] = kSampleOccluded;  // 40 frames of HEAD_C
  for (int64_t f = 100; f < 180; ++f)
    m.flags[m.sample_index(f, 4)] = kSampleOccluded;  // 80 frames of UL
  CleanOptions o;
  o.max_gap_frames = 60;
  o.method = FillMethod::kRigid;
  const CleanReport r = Clean(m, o);
  EXPECT_EQ(r.gaps_left, 1);  // UL's 80 frames: too long, nothing invented
  EXPECT_FALSE(SampleHasPosition(m.flags[m.sample_index(120, 4)]));
  for (int64_t f = 50; f < 90; ++f) {
    EXPECT_LT((m.position(f, 3) - truth.position(f, 3)).norm(), 1e-3f);  // exact: the head is rigid
    EXPECT_TRUE(m.flags[m.sample_index(f, 3)] & kSampleFilled);
  }
}

}  // namespace
}  // namespace facemo::preprocess
