// Single frames of a synthesis as PNGs (facemo-face render): the face at the moments animators
// check first (a closure, the widest opening, the broadest smile) or at given times, drawn by the
// preview's renderer (synth/preview.h), from the synthesis's weights.csv.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "core/labels.h"

namespace facemo::synth {

// weights.csv as facemo-synth writes it (docs/formats/weights-csv.md): a header "time_s,NAME,...",
// then one row a frame, times increasing.
struct WeightCurves {
  std::string source;  // the file, for messages
  std::vector<std::string> names;
  std::vector<double> times_s;
  Eigen::MatrixXd values;  // names x frames
  // Linear between frames, held at the ends.
  Eigen::VectorXd At(double t) const;
};
// Throws facemo::Error naming the file, the line and the field; allocates no more than the file
// holds.
WeightCurves ReadWeightsCsv(const std::filesystem::path& path);

// Phones from a TextGrid (its tier "phones") or a label file (core/labels.h).
std::vector<TimedLabel> ReadPhones(const std::filesystem::path& path);

struct RenderFramesOptions {
  std::string face;     // the head to draw (the synthesis's face.glb, or the head it animated)
  std::string weights;  // weights.csv
  std::string phones;   // optional phones.TextGrid (tier phones) or label file: closures on p b m
  // Moments: closure, open, smile, or a time in seconds; each becomes NAME.png (t1.250.png).
  std::vector<std::string> at = {"closure", "open", "smile"};
  std::string renderer = "gl";  // gl or sketch
  int size_px = 480;
  std::filesystem::path out;  // a folder; existing PNGs of the same names are refused
  void Check() const;         // throws facemo::UsageError naming the option
};

struct RenderedFrame {
  std::string name;
  double time_s = 0;
  std::filesystem::path png;
};

struct RenderFramesSummary {
  std::vector<RenderedFrame> frames;
  std::string renderer;  // what drew them
  double render_ms = 0;  // per frame
};

RenderFramesSummary RunRenderFrames(const RenderFramesOptions& options);

}  // namespace facemo::synth
