// The preview video: the animated face rendered per frame with the time, the phone and the
// expression written on it, encoded to H.264 MP4 with the speech muxed in sync (AAC). Drawn by
// OpenGL ES (synth/render_gl.h: every mesh with its colours and textures, depth-tested, smooth,
// lit); the sketch renderer (flat-shaded morphable meshes in painter's order, OpenCV) is what
// facemo drew before, kept for comparison and for machines with no EGL.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/face_model.h"
#include "core/labels.h"
#include "core/wav.h"

namespace facemo::synth {

struct PreviewOptions {
  int size_px = 480;            // square frame
  double fps = 30.0;            // frames per second of the video (the weights are resampled)
  std::string caption;          // first line, e.g. "happy, intensity 1"
  std::string renderer = "gl";  // gl, or sketch (the old flat-shaded drawing)
};

struct PreviewSummary {
  int64_t frames = 0;
  std::string renderer;  // what drew it: the GL renderer's description, or "sketch (...)"
  double render_ms = 0;  // per frame, drawing only (not encoding)
};

// A face drawn at given weights by either renderer, for the preview and single frames.
class PreviewRenderer {
 public:
  // renderer "gl" falls back to "sketch" (with a warning naming why) when no OpenGL ES context
  // can be made; any other value than gl and sketch is a facemo::UsageError.
  PreviewRenderer(const FaceModel& face, const std::vector<std::string>& names, int size_px,
                  const std::string& renderer);
  ~PreviewRenderer();
  void Render(const Eigen::VectorXd& weights, unsigned char* bgr);  // size x size x 3
  const std::string& description() const { return description_; }

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::string description_;
};

// names/weights: weight curves (names x frames at rate_hz); phones: written under the face at
// their times.
PreviewSummary WritePreview(const std::filesystem::path& path, const FaceModel& face,
                            const std::vector<std::string>& names, const Eigen::MatrixXd& weights,
                            double rate_hz, const std::vector<TimedLabel>& phones,
                            const Audio& audio, const PreviewOptions& options);

// One frame of the face at the given weights by the sketch renderer (BGR, size x size).
void RenderFace(const std::vector<FaceMeshGeometry>& meshes, const std::vector<std::string>& names,
                const Eigen::VectorXd& weights, int size_px, unsigned char* bgr);

}  // namespace facemo::synth
