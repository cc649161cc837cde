// Head normalization (paper Sec. III; facemo-normalize): every frame is brought into one head
// frame whose origin is the nose marker and whose axes are those of a reference frame, by a
// least-squares rigid fit (Kabsch 1976, via SVD) of all available rigid markers onto their
// positions in the reference frame. Frames with fewer than three rigid markers, or whose fit
// residual stays above the threshold after dropping outliers, are flagged and their samples
// marked occluded, never silently used. docs/normalize.md.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/markers.h"
#include "core/progress.h"

namespace facemo::preprocess {

struct NormalizeOptions {
  // Rigid markers (nose, eye corners, head band); those absent from the take are ignored.
  std::vector<std::string> rigid_markers = {"NOSE_TIP", "NOSE_BRIDGE", "EYE_IN_L",
                                            "EYE_IN_R", "EYE_OUT_L",   "EYE_OUT_R",
                                            "HEAD_L",   "HEAD_C",      "HEAD_R"};
  std::string nose_marker = "NOSE_TIP";            // the origin of the head frame
  std::string upper_lip = "UL", lower_lip = "LL";  // for the automatic reference: lips closed
  std::optional<int64_t> reference_frame;  // frame index in the reference take; default: automatic
  double max_rms_mm =
      1.0;  // fit residual (RMS over the rigid markers used) above which a frame is flagged
  // The head is heavy and its motion slow; marker noise is white. Poses are smoothed by a Gaussian
  // of this standard deviation in time (0.03 s: a -3 dB point near 6 Hz, above the 0.1-3 Hz of
  // head turns and nods); 0 keeps the per-frame fits.
  double pose_smoothing_s = 0.03;
  void Check() const;
};

enum class PoseStatus { kOk, kTooFewRigid, kResidual };
const char* PoseStatusName(PoseStatus s);  // "ok", "too_few_rigid", "residual"

struct HeadPose {
  Eigen::Isometry3d world_from_head = Eigen::Isometry3d::Identity();
  double rms_mm = 0.0;  // fit residual over the rigid markers used
  int rigid_used = 0;
  PoseStatus status = PoseStatus::kOk;
};

struct RigidTemplate {
  std::vector<std::string> labels;
  std::vector<Eigen::Vector3d> head_mm;  // each rigid marker in the head frame (nose at the origin)
  int64_t reference_frame = 0;
};

// The template from one frame of a take: rigid markers relative to the nose, in that frame's
// axes. Throws facemo::Error if the frame lacks the nose or has fewer than three rigid markers.
RigidTemplate MakeTemplate(const MarkerTrajectories& markers, const NormalizeOptions& options);

// Head poses of every frame against the template; markers_in_head receives the normalized
// markers (flags kept; samples of flagged frames marked occluded).
std::vector<HeadPose> Normalize(const MarkerTrajectories& markers, const RigidTemplate& tmpl,
                                const NormalizeOptions& options,
                                MarkerTrajectories* markers_in_head,
                                Progress& progress = Progress::Silent());

// Least-squares rigid transform b_from_a minimising sum |b_from_a * a_i - b_i|^2 (Kabsch, with
// the reflection fix). a, b: 3 x N, column i = point i.
Eigen::Isometry3d FitRigid(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b);

// The whole stage on take folders: reads `input` (and the reference take), writes `output` with
// normalized take.c3d, head_pose.csv, the other files copied; options recorded in take.json.
struct NormalizeSummary {
  int64_t frames = 0;
  int64_t flagged = 0;
  double median_rms_mm = 0.0;
  int64_t reference_frame = 0;
};
NormalizeSummary NormalizeTakeFolder(const std::filesystem::path& input,
                                     const std::filesystem::path& output,
                                     const std::optional<std::filesystem::path>& reference_take,
                                     const NormalizeOptions& options,
                                     Progress& progress = Progress::Silent());

}  // namespace facemo::preprocess
