// facemo-normalize recovers the performer's head motion and its head-free face.
#include "preprocess/normalize.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "core/c3d.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/take.h"
#include "tests/support/testing.h"

namespace facemo::preprocess {
namespace {

using facemo::testing::ScratchDir;

std::vector<Eigen::Isometry3d> ReadPoses(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<Eigen::Isometry3d> poses;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<double> v;
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::atof(cell.c_str()));
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.linear() = Eigen::Quaterniond(v[1], v[2], v[3], v[4]).normalized().toRotationMatrix();
    p.translation() = Eigen::Vector3d(v[5], v[6], v[7]);
    poses.push_back(p);
  }
  return poses;
}

double AngleDeg(const Eigen::Matrix3d& r) { return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI; }

TEST(FitRigid, ExactOnNoiselessPoints) {
  std::mt19937 g(1);
  std::normal_distribution<double> nd(0, 50);
  Eigen::Matrix3Xd a(3, 6);
  for (int i = 0; i < 6; ++i) a.col(i) = Eigen::Vector3d(nd(g), nd(g), nd(g));
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(10, -1600, 35);
  const Eigen::Matrix3Xd b = t * a;
  const Eigen::Isometry3d fit = FitRigid(a, b);
  EXPECT_LT((fit.matrix() - t.matrix()).norm(), 1e-9);
  EXPECT_NEAR(fit.linear().determinant(), 1.0, 1e-12);  // a rotation, never a reflection
}

// The performer's head poses (truth/head_poses.csv) are recovered up to the one constant transform
// between its head frame and the normalized frame (nose origin, reference-frame axes).
TEST(NormalizePerformer, RecoversHeadPosesAndTheHeadFreeFace) {
  const std::filesystem::path session = FACEMO_TEST_SESSION;
  if (!std::filesystem::exists(session / "performer.json"))
    GTEST_SKIP() << "the performer session was not made (festival missing?)";
  ScratchDir scratch;
  for (const char* name : {"s001_happy", "s002_sad", "s002_neutral"}) {
    SCOPED_TRACE(name);
    const std::filesystem::path take = session / name, out = scratch / name;
    const std::string neutral = std::string(name).substr(0, 4) + "_neutral";
    const NormalizeSummary s =
        NormalizeTakeFolder(take, out, session / neutral, NormalizeOptions{});
    EXPECT_EQ(s.flagged, 0);
    const auto est = ReadPoses(out / "head_pose.csv"),
               truth = ReadPoses(take / "truth" / "head_poses.csv");
    ASSERT_EQ(est.size(), truth.size());
    // head_from_norm per frame; its chordal mean is the constant relation.
    Eigen::Matrix3d rsum = Eigen::Matrix3d::Zero();
    Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
    std::vector<Eigen::Isometry3d> c(est.size());
    for (size_t f = 0; f < est.size(); ++f) {
      c[f] = truth[f].inverse() * est[f];
      rsum += c[f].linear();
      tsum += c[f].translation();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(rsum, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Isometry3d mean = Eigen::Isometry3d::Identity();
    mean.linear() = svd.matrixU() * svd.matrixV().transpose();
    mean.translation() = tsum / static_cast<double>(est.size());
    std::vector<double> deg, mm;
    for (size_t f = 0; f < est.size(); ++f) {
      const Eigen::Isometry3d d = mean.inverse() * c[f];  // identity for a perfect estimate
      deg.push_back(AngleDeg(d.linear()));
      mm.push_back(d.translation().norm());  // at the nose, the normalized origin
    }
    // Noise 0.25 mm per axis on 9 rigid markers some 30 mm from their centroid limits a single
    // frame's fit to ~0.25 degrees and ~0.14 mm; the pose smoothing (local lines over +-90 ms)
    // brings that down some threefold inside the take. At its first and last few frames the window
    // is one-sided and the error about twice as large: hence the 99th percentiles and looser
    // maxima.
    auto rms = [](const std::vector<double>& v) {
      double sum = 0;
      for (double e : v) sum += e * e / static_cast<double>(v.size());
      return std::sqrt(sum);
    };
    auto p99 = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() * 99 / 100];
    };
    std::printf("%s: rotation rms %.3f p99 %.3f max %.3f deg; nose rms %.3f p99 %.3f max %.3f mm\n",
                name, rms(deg), p99(deg), *std::max_element(deg.begin(), deg.end()), rms(mm),
                p99(mm), *std::max_element(mm.begin(), mm.end()));
    EXPECT_LT(rms(deg), 0.1);
    EXPECT_LT(p99(deg), 0.2);
    // Every frame, the ends of the take included (where the pose smoothing widens): the issue's
    // 0.2 degree; the nose within 0.25 mm, the performer's marker noise per axis.
    EXPECT_LT(*std::max_element(deg.begin(), deg.end()), 0.2);
    EXPECT_LT(rms(mm), 0.1);
    EXPECT_LT(p99(mm), 0.2);
    EXPECT_LT(*std::max_element(mm.begin(), mm.end()), 0.25);

    // Normalized markers against the truth's head-free face: clean markers in the truth head
    // frame, carried by the constant transform into the normalized frame.
    const MarkerTrajectories norm = ReadTakeFolder(out).markers;
    const MarkerTrajectories clean = ReadC3d(take / "truth" / "clean.c3d").points;
    const nlohmann::json defects = ReadJsonFile(take / "truth" / "defects.json");
    double sum_sq = 0;
    size_t n = 0;
    for (int64_t f = 0; f < norm.frame_count; ++f) {
      const Eigen::Isometry3d norm_from_world = (truth[static_cast<size_t>(f)] * mean).inverse();
      for (int k = 0; k < 10; ++k) {  // the ten lip markers
        const size_t sidx = norm.sample_index(f, k);
        if (!SampleHasPosition(norm.flags[sidx])) continue;
        bool spike = false;
        for (const auto& sp : defects["spikes"])
          spike = spike || (sp["frame_index"] == f && norm.FindMarker(sp["marker"]) == k);
        if (spike) continue;
        const Eigen::Vector3d want = norm_from_world * clean.position(f, k).cast<double>();
        sum_sq += (norm.position(f, k).cast<double>() - want).squaredNorm();
        n += 3;
      }
    }
    // Per coordinate: the 0.25 mm marker noise and a little pose jitter.
    EXPECT_LT(std::sqrt(sum_sq / static_cast<double>(n)), 0.3);
  }
}

TEST(Normalize, FlagsFramesItCannotTrustAndSurvivesASpike) {
  MarkerTrajectories m;
  m.labels = {"NOSE_TIP", "EYE_OUT_L", "EYE_OUT_R", "HEAD_C", "UL", "LL"};
  m.rate_hz = 120;
  m.Resize(5);
  const Eigen::Vector3d pts[6] = {{0, -5, 108}, {45, 35, 70},  {-45, 35, 70},
                                  {0, 92, 82},  {0, -25, 100}, {0, -35, 98}};
  for (int64_t f = 0; f < 5; ++f) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.05 * static_cast<double>(f), Eigen::Vector3d::UnitY())
                        .toRotationMatrix();
    pose.translation() = Eigen::Vector3d(0, 0, 1650);
    for (int k = 0; k < 6; ++k) {
      m.set_position(f, k, (pose * pts[k]).cast<float>());
      m.flags[m.sample_index(f, k)] = 0;
    }
  }
  // Frame 2: a 10 mm spike on HEAD_C. Frame 3: two rigid markers lost.
  m.set_position(2, 3, m.position(2, 3) + Eigen::Vector3f(10, 0, 0));
  m.flags[m.sample_index(3, 1)] = kSampleOccluded;
  m.flags[m.sample_index(3, 2)] = kSampleOccluded;
  NormalizeOptions o;
  o.rigid_markers = {"NOSE_TIP", "EYE_OUT_L", "EYE_OUT_R", "HEAD_C"};
  o.reference_frame = 0;
  o.pose_smoothing_s = 0;  // this head turns 3 degrees a frame: per-frame fits only
  const RigidTemplate t = MakeTemplate(m, o);
  MarkerTrajectories out;
  const auto poses = Normalize(m, t, o, &out);
  EXPECT_EQ(poses[2].status, PoseStatus::kOk);  // the spiked marker was dropped
  EXPECT_EQ(poses[2].rigid_used, 3);
  EXPECT_EQ(poses[3].status, PoseStatus::kTooFewRigid);
  EXPECT_FALSE(SampleHasPosition(out.flags[out.sample_index(3, 4)]));  // flagged, not silently used
  // The lips of frame 4 come back to their head-frame place (nose at the origin).
  EXPECT_LT((out.position(4, 4).cast<double>() - (pts[4] - pts[0])).norm(), 1e-3);
  o.nose_marker = "NOSE";
  EXPECT_THROW(MakeTemplate(m, o), Error);
}

TEST(NormalizeCli, RefusesToOverwriteAndNamesMissingMarkers) {
  ScratchDir scratch;
  Take t;
  t.markers.labels = {"A", "B", "C"};
  t.markers.rate_hz = 120;
  t.markers.Resize(3);
  WriteTakeFolder(scratch / "t", t);
  auto r = facemo::testing::RunFacemo("normalize",
                                      {(scratch / "t").string(), "-o", (scratch / "n").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("NOSE_TIP"), std::string::npos) << r.err;
  r = facemo::testing::RunFacemo("normalize",
                                 {(scratch / "t").string(), "-o", (scratch / "t").string()});
  EXPECT_EQ(r.exit_code, 1) << r.err;  // an output that exists is not a usage error
}

}  // namespace
}  // namespace facemo::preprocess
