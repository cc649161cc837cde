#include "preprocess/normalize.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/take.h"

namespace facemo::preprocess {
namespace {

bool Usable(const MarkerTrajectories& m, int64_t f, int k) {
  return k >= 0 && SampleHasPosition(m.flags[m.sample_index(f, k)]);
}

// Gaussian-weighted local linear regression of the good poses (sigma in frames), never across a
// flagged frame: a weighted mean would lag the motion where the window is one-sided (the ends of
// the take, the edges of a flagged stretch); a local line does not. Rotations are fitted on the
// hemisphere-aligned quaternion components and renormalized (accurate for the small spread in
// one window).
void SmoothPoses(std::vector<HeadPose>& poses, double sigma) {
  // Where the window is one-sided the local line is fitted from half the poses and extrapolated
  // to its end, which triples its variance: there the kernel widens, up to kWiden times, so that
  // the ends of the take are as steady as its middle.
  constexpr double kWiden = 3.0;
  const int64_t half = static_cast<int64_t>(std::ceil(3 * sigma));
  const int64_t n = static_cast<int64_t>(poses.size());
  auto ok = [&](int64_t g) { return poses[static_cast<size_t>(g)].status == PoseStatus::kOk; };
  std::vector<Eigen::Isometry3d> smoothed(poses.size());
  for (int64_t f = 0; f < n; ++f) {
    if (!ok(f)) continue;
    int64_t lo = f, hi = f;
    while (lo > std::max<int64_t>(0, f - half) && ok(lo - 1)) --lo;
    while (hi < std::min<int64_t>(n - 1, f + half) && ok(hi + 1)) ++hi;
    const double sided = static_cast<double>(std::min(f - lo, hi - f)) / static_cast<double>(half);
    const double sigma_f = sigma * (1.0 + (kWiden - 1.0) * (1.0 - std::min(1.0, sided)));
    if (sigma_f > sigma) {
      const int64_t wide = static_cast<int64_t>(std::ceil(3 * sigma_f));
      while (lo > std::max<int64_t>(0, f - wide) && ok(lo - 1)) --lo;
      while (hi < std::min<int64_t>(n - 1, f + wide) && ok(hi + 1)) ++hi;
    }
    const Eigen::Quaterniond q0(poses[static_cast<size_t>(f)].world_from_head.linear());
    // Weighted sums for the line y = a + b * dt: s0 = sum w, s1 = sum w dt, s2 = sum w dt^2.
    double s0 = 0, s1 = 0, s2 = 0;
    Eigen::Matrix<double, 7, 1> y0 = Eigen::Matrix<double, 7, 1>::Zero(), y1 = y0;
    for (int64_t g = lo; g <= hi; ++g) {
      const double dt = static_cast<double>(g - f);
      const double w = std::exp(-0.5 * dt * dt / (sigma_f * sigma_f));
      Eigen::Quaterniond q(poses[static_cast<size_t>(g)].world_from_head.linear());
      if (q.dot(q0) < 0) q.coeffs() = -q.coeffs();
      Eigen::Matrix<double, 7, 1> y;
      y << q.coeffs(), poses[static_cast<size_t>(g)].world_from_head.translation();
      s0 += w, s1 += w * dt, s2 += w * dt * dt;
      y0 += w * y;
      y1 += w * dt * y;
    }
    const double det = s0 * s2 - s1 * s1;
    const Eigen::Matrix<double, 7, 1> a =
        det > 1e-9 ? ((s2 * y0 - s1 * y1) / det).eval() : (y0 / s0).eval();
    Eigen::Quaterniond q;
    q.coeffs() = a.head<4>().normalized();
    smoothed[static_cast<size_t>(f)].setIdentity();
    smoothed[static_cast<size_t>(f)].linear() = q.toRotationMatrix();
    smoothed[static_cast<size_t>(f)].translation() = a.tail<3>();
  }
  for (size_t f = 0; f < poses.size(); ++f) {
    if (poses[f].status == PoseStatus::kOk) poses[f].world_from_head = smoothed[f];
  }
}

}  // namespace

const char* PoseStatusName(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "ok";
    case PoseStatus::kTooFewRigid:
      return "too_few_rigid";
    case PoseStatus::kResidual:
      return "residual";
  }
  return "?";
}

void NormalizeOptions::Check() const {
  CheckOption(rigid_markers.size() >= 3, "rigid_markers",
              std::to_string(rigid_markers.size()) + " markers", "at least 3 markers");
  CheckOption(pose_smoothing_s >= 0 && pose_smoothing_s < 1, "pose_smoothing_s", pose_smoothing_s,
              "0 <= s < 1");
  CheckPositive("max_rms_mm", max_rms_mm, "mm");
}

Eigen::Isometry3d FitRigid(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  const Eigen::Vector3d ca = a.rowwise().mean(), cb = b.rowwise().mean();
  const Eigen::Matrix3d h = (a.colwise() - ca) * (b.colwise() - cb).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0)
    d(2, 2) = -1.0;  // no reflections
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = svd.matrixV() * d * svd.matrixU().transpose();
  t.translation() = cb - t.linear() * ca;
  return t;
}

RigidTemplate MakeTemplate(const MarkerTrajectories& m, const NormalizeOptions& o) {
  o.Check();
  const int nose = m.FindMarker(o.nose_marker);
  if (nose < 0)
    throw Error("normalize: nose marker '" + o.nose_marker + "': expected in the take's labels");
  int64_t ref = 0;
  auto rigid_count = [&](int64_t f) {
    int n = 0;
    for (const auto& l : o.rigid_markers) n += Usable(m, f, m.FindMarker(l));
    return n;
  };
  if (o.reference_frame) {
    ref = *o.reference_frame;
    if (ref < 0 || ref >= m.frame_count) {
      throw Error("normalize: reference_frame " + std::to_string(ref) + ": expected 0.." +
                  std::to_string(m.frame_count - 1));
    }
  } else {
    // Automatic: among frames where every rigid marker and the nose are seen, the one with the
    // lips closest together (mouth closed, the paper's reference); the first such frame if the
    // lip markers are absent.
    const int ul = m.FindMarker(o.upper_lip), ll = m.FindMarker(o.lower_lip);
    int best_rigid = 0;
    double best_gap = 1e300;
    for (int64_t f = 0; f < m.frame_count; ++f) {
      const int n = rigid_count(f);
      if (n < best_rigid || !Usable(m, f, nose)) continue;
      const double gap = Usable(m, f, ul) && Usable(m, f, ll)
                             ? (m.position(f, ul) - m.position(f, ll)).norm()
                             : 0.0;
      if (n > best_rigid || gap < best_gap) best_rigid = n, best_gap = gap, ref = f;
    }
  }
  if (!Usable(m, ref, nose) || rigid_count(ref) < 3) {
    throw Error("normalize: reference frame " + std::to_string(ref) +
                ": expected the nose and at least 3 rigid markers, found " +
                std::to_string(rigid_count(ref)));
  }
  RigidTemplate t;
  t.reference_frame = ref;
  const Eigen::Vector3d origin = m.position(ref, nose).cast<double>();
  for (const auto& l : o.rigid_markers) {
    const int k = m.FindMarker(l);
    if (!Usable(m, ref, k)) continue;
    t.labels.push_back(l);
    t.head_mm.push_back(m.position(ref, k).cast<double>() - origin);
  }
  // One frame's markers carry its noise into every pose. Refine: bring every frame into this
  // frame's axes, average each rigid marker there (a Procrustes mean), re-centre on the nose.
  // The axes stay the reference frame's; the noise of the template drops by the sqrt of the frames.
  MarkerTrajectories in_head;
  const std::vector<HeadPose> poses = Normalize(m, t, o, &in_head);
  std::vector<Eigen::Vector3d> sum(t.labels.size(), Eigen::Vector3d::Zero());
  std::vector<int> count(t.labels.size(), 0);
  Eigen::Vector3d nose_sum = Eigen::Vector3d::Zero();
  int nose_count = 0;
  for (int64_t f = 0; f < m.frame_count; ++f) {
    if (poses[static_cast<size_t>(f)].status != PoseStatus::kOk || !Usable(in_head, f, nose))
      continue;
    for (size_t i = 0; i < t.labels.size(); ++i) {
      const int k = m.FindMarker(t.labels[i]);
      if (!Usable(in_head, f, k)) continue;
      // Only markers that agree with the fit: a spike the fit dropped must not enter the mean.
      const Eigen::Vector3d p =
          in_head.position(f, k).cast<double>() - in_head.position(f, nose).cast<double>();
      if ((p - t.head_mm[i]).norm() > 3.0 * o.max_rms_mm) continue;
      sum[i] += in_head.position(f, k).cast<double>();
      ++count[i];
    }
    nose_sum += in_head.position(f, nose).cast<double>();
    ++nose_count;
  }
  if (nose_count > 0) {
    const Eigen::Vector3d nose_mean = nose_sum / nose_count;
    for (size_t i = 0; i < t.labels.size(); ++i) {
      if (count[i] > 0) t.head_mm[i] = sum[i] / count[i] - nose_mean;
    }
  }
  return t;
}

std::vector<HeadPose> Normalize(const MarkerTrajectories& m, const RigidTemplate& tmpl,
                                const NormalizeOptions& o, MarkerTrajectories* out,
                                Progress& progress) {
  std::vector<int> idx;
  for (const auto& l : tmpl.labels) idx.push_back(m.FindMarker(l));
  std::vector<HeadPose> poses(static_cast<size_t>(m.frame_count));
  if (out) *out = m;
  progress.Begin("normalize", m.frame_count);
  for (int64_t f = 0; f < m.frame_count; ++f) {
    std::vector<size_t> used;
    for (size_t i = 0; i < idx.size(); ++i) {
      if (Usable(m, f, idx[i])) used.push_back(i);
    }
    HeadPose& pose = poses[static_cast<size_t>(f)];
    // Fit, then drop the worst marker while the residual is too high and three remain (a spike or
    // a swapped label on one rigid marker must not tilt the head).
    while (true) {
      if (used.size() < 3) {
        pose.status = PoseStatus::kTooFewRigid;
        break;
      }
      Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(used.size())),
          b(3, static_cast<Eigen::Index>(used.size()));
      for (size_t j = 0; j < used.size(); ++j) {
        a.col(static_cast<Eigen::Index>(j)) = tmpl.head_mm[used[j]];
        b.col(static_cast<Eigen::Index>(j)) = m.position(f, idx[used[j]]).cast<double>();
      }
      pose.world_from_head = FitRigid(a, b);
      const Eigen::Matrix3Xd r = (pose.world_from_head * a) - b;
      const Eigen::VectorXd err = r.colwise().norm();
      pose.rms_mm = std::sqrt(err.squaredNorm() / static_cast<double>(used.size()));
      pose.rigid_used = static_cast<int>(used.size());
      if (pose.rms_mm <= o.max_rms_mm) {
        pose.status = PoseStatus::kOk;
        break;
      }
      if (used.size() == 3) {
        pose.status = PoseStatus::kResidual;
        break;
      }
      Eigen::Index worst = 0;
      err.maxCoeff(&worst);
      used.erase(used.begin() + worst);
    }
    progress.Advance();
  }
  progress.End();
  if (o.pose_smoothing_s > 0 && m.rate_hz > 0) SmoothPoses(poses, o.pose_smoothing_s * m.rate_hz);
  for (int64_t f = 0; f < m.frame_count && out; ++f) {
    const HeadPose& pose = poses[static_cast<size_t>(f)];
    {
      const Eigen::Isometry3d head_from_world = pose.world_from_head.inverse();
      for (int k = 0; k < m.marker_count(); ++k) {
        const size_t s = m.sample_index(f, k);
        if (pose.status != PoseStatus::kOk) {
          out->flags[s] |= kSampleOccluded;  // no trustworthy head pose: not used downstream
          out->flags[s] &= static_cast<uint8_t>(~(kSampleFilled | kSampleInterpolated));
          continue;
        }
        if (!SampleHasPosition(m.flags[s])) continue;
        out->set_position(f, k, (head_from_world * m.position(f, k).cast<double>()).cast<float>());
      }
    }
  }
  return poses;
}

NormalizeSummary NormalizeTakeFolder(const std::filesystem::path& input,
                                     const std::filesystem::path& output,
                                     const std::optional<std::filesystem::path>& reference_take,
                                     const NormalizeOptions& o, Progress& progress) {
  o.Check();
  if (std::filesystem::exists(output / "take.json"))
    throw Error(output.string() + ": already holds a take; nothing is overwritten");
  Take take = ReadTakeFolder(input);
  const RigidTemplate tmpl = WithContext("making the reference template", [&] {
    if (reference_take)
      return MakeTemplate(
          ReadTakeFolder(*reference_take, {.verify_checksums = true, .read_audio = false}).markers,
          o);
    return MakeTemplate(take.markers, o);
  });
  MarkerTrajectories normalized;
  const std::vector<HeadPose> poses = Normalize(take.markers, tmpl, o, &normalized, progress);

  std::filesystem::create_directories(output);
  NormalizeSummary summary;
  summary.frames = take.markers.frame_count;
  summary.reference_frame = tmpl.reference_frame;
  std::string csv = "frame,qw,qx,qy,qz,tx_mm,ty_mm,tz_mm,rms_mm,rigid_used,status\n";
  std::vector<double> rms;
  nlohmann::json flagged = nlohmann::json::array();
  for (size_t f = 0; f < poses.size(); ++f) {
    const HeadPose& p = poses[f];
    const Eigen::Quaterniond q(p.world_from_head.linear());
    const Eigen::Vector3d t = p.world_from_head.translation();
    csv += std::to_string(f) + "," + FormatFixed(q.w(), 9) + "," + FormatFixed(q.x(), 9) + "," +
           FormatFixed(q.y(), 9) + "," + FormatFixed(q.z(), 9) + "," + FormatFixed(t.x(), 4) + "," +
           FormatFixed(t.y(), 4) + "," + FormatFixed(t.z(), 4) + "," + FormatFixed(p.rms_mm, 4) +
           "," + std::to_string(p.rigid_used) + "," + PoseStatusName(p.status) + "\n";
    if (p.status == PoseStatus::kOk)
      rms.push_back(p.rms_mm);
    else
      flagged.push_back(static_cast<int64_t>(f));
  }
  summary.flagged = static_cast<int64_t>(flagged.size());
  if (!rms.empty()) {
    std::nth_element(rms.begin(), rms.begin() + static_cast<long>(rms.size() / 2), rms.end());
    summary.median_rms_mm = rms[rms.size() / 2];
  }
  WriteTextFileAtomically(output / "head_pose.csv", csv);

  Take out = take;
  out.markers = normalized;
  out.attachments["head_pose"] = "head_pose.csv";
  nlohmann::json templ = nlohmann::json::object();
  for (size_t i = 0; i < tmpl.labels.size(); ++i)
    templ[tmpl.labels[i]] = {tmpl.head_mm[i].x(), tmpl.head_mm[i].y(), tmpl.head_mm[i].z()};
  out.manifest.extra["normalize"] = {
      {"from", input.string()},
      {"reference_take", reference_take ? reference_take->string() : input.string()},
      {"reference_frame", tmpl.reference_frame},
      {"nose_marker", o.nose_marker},
      {"template_mm", templ},
      {"max_rms_mm", o.max_rms_mm},
      {"pose_smoothing_s", o.pose_smoothing_s},
      {"median_rms_mm", summary.median_rms_mm},
      {"flagged_frames", flagged},
      {"frame", "head frame: origin at the nose marker, axes of the reference frame, mm"}};
  WriteDerivedTakeFolder(input, output, out);
  return summary;
}

}  // namespace facemo::preprocess
