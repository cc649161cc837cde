// The synthesis viewer (docs/formats/viewer.md): one self-contained HTML page beside face.glb that
// plays the animation with its speech in any browser, opened from disk (no server, no network):
// three.js and the viewer's script are inlined (bundled at build time), face.glb and the speech
// are embedded as base64, and the phones and the most active weight curves are drawn under the
// face, with play, pause and scrubbing.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "core/labels.h"

namespace facemo::synth {

struct ViewerContent {
  std::string title;          // e.g. "happy, intensity 1: 'the sentence'"
  std::filesystem::path glb;  // face.glb
  std::filesystem::path wav;  // the speech as a WAV file; empty: a silent viewer
  std::string animation;      // the glTF animation to play (facemo-synth's)
  double duration_s = 0;
  std::vector<TimedLabel> phones;
  std::vector<std::string> curve_names;  // drawn under the face
  Eigen::MatrixXf curves;                // curve_names x frames at curve_rate_hz
  double curve_rate_hz = 30;
};

// False when the build had no three.js (./facemo installs it): no viewer can be written.
bool ViewerAvailable();

// Writes the page atomically. Throws facemo::Error naming the path when the viewer is not
// available or a file cannot be read or embedded (more than 1 GiB).
void WriteViewer(const std::filesystem::path& path, const ViewerContent& content);

// The indices of the k rows of weights (names x frames) that move the face most (largest sum).
std::vector<int> MostActiveRows(const Eigen::MatrixXf& weights, int k);

}  // namespace facemo::synth
