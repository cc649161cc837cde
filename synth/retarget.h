// The retarget stage as a typed call (docs/synth.md, "A captured take onto a head"): a normalized
// take (markers in the speaker's head frame) onto a head, through the same face side as a
// synthesis (synth/face_outputs.h): weights.csv, the animated face.glb, viewer.html with the take's
// own sound, preview.mp4, plots and a report, into a folder written whole or not at all.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/progress.h"
#include "synth/quality.h"

namespace facemo::synth {

struct RetargetOptions {
  std::filesystem::path take;  // a normalized take folder (facemo-normalize)
  std::string face;            // the head (.glb/.gltf)
  // How the markers map onto it: the speaker's ROM calibration (facemo-learn rom; recommended,
  // any ARKit head), or the head's targets at marked vertices (a file, else the face's own).
  std::string calibration, marker_vertices;
  // Without a calibration, the frame whose markers are the head's rest pose (-1: the median of
  // the take's first 0.25 s, when a performer is at rest before speaking).
  int64_t rest_frame = -1;
  double gltf_rate = 30;
  bool preview = true, viewer = true;
  std::string renderer = "gl";
  bool strict = false;    // quality warnings make RunRetarget throw, output kept
  bool seal_lips = true;  // the head's lips held together at P, B and M (synth/lip_seal.h)
  std::filesystem::path out;
  void Check() const;  // throws facemo::UsageError naming the option
};

struct RetargetSummary {
  int64_t frames = 0;
  double rate_hz = 0;
  int animated_targets = 0;
  std::vector<std::string> weight_names;
  std::vector<QualityWarning> warnings;
  double jaw_open_aperture_r = 0;  // NaN without jawOpen or the lips
};

// Throws facemo::Error naming the file and what is missing: a take that is not normalized, a
// take without markers the calibration or the marker-vertex file names, a head without the
// calibration's shapes.
RetargetSummary RunRetarget(const RetargetOptions& options, Progress& progress);

}  // namespace facemo::synth
