// The preview video: the animated face rendered per frame with OpenCV (flat-shaded
// triangles, painter's order, a front view fitted to the morphable meshes) with the time, the
// phone and the expression written on it, encoded to MP4 with the speech muxed in sync.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "core/face_model.h"
#include "core/labels.h"
#include "core/wav.h"

namespace facemo::synth {

struct PreviewOptions {
  int size_px = 480;    // square frame
  double fps = 30.0;    // frames per second of the video (the weights are resampled)
  std::string caption;  // first line, e.g. "happy, intensity 1"
};

// meshes: the face's morphable meshes; names/weights: weight curves (names x frames at rate_hz);
// phones: written under the face at their times. Returns the number of video frames.
int64_t WritePreview(const std::filesystem::path& path, const std::vector<FaceMeshGeometry>& meshes,
                     const std::vector<std::string>& names, const Eigen::MatrixXd& weights,
                     double rate_hz, const std::vector<TimedLabel>& phones, const Audio& audio,
                     const PreviewOptions& options);

// One frame of the face at the given weights (BGR, size x size), for tests and thumbnails.
void RenderFace(const std::vector<FaceMeshGeometry>& meshes, const std::vector<std::string>& names,
                const Eigen::VectorXd& weights, int size_px, unsigned char* bgr);

}  // namespace facemo::synth
