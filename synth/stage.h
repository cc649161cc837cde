// The synth stage as a typed call (docs/synth.md): SynthOptions names the phones (a file, or text
// with or without speech), the learned models, the face and the output folder; RunSynth makes the
// markers (synth.c3d), the curves, the face's weights (weights.csv, face.glb), the preview video,
// the plots and the report, into a folder written whole or not at all.
#pragma once

#include <filesystem>
#include <string>

#include "core/progress.h"
#include "learn/coart_select.h"
#include "learn/coarticulation.h"
#include "synth/quality.h"
#include "synth/synthesis.h"

namespace facemo::synth {

struct SynthOptions {
  // The phones: phones (TextGrid or 'start end label' lines, `tier`, `phoneset`), or text (aligned
  // to `audio` by facemo-align, or timed by the learned durations without it).
  std::string phones, tier = "phones", phoneset = "arpabet", text, audio, corrections = "none";
  std::string coart, visemes;        // coart.json, key-visemes.json
  std::string coart_model = "file";  // file (its kind), deng2006, trajectory, window, fusion
  std::string expression_space, expression;  // both or neither
  std::string intensity = "1";               // 0..1, or a file of 'time value' lines
  double rate = 120, gltf_rate = 30;         // marker frames / animation keys per second
  PatchOptions patch;
  std::string face, rbf, marker_vertices;  // the face and how markers map onto it
  // The speaker's ROM calibration (facemo-learn rom): the solve explains the markers with the
  // speaker's own displacement per shape, not the head's (synth/face_fit.h); needs no marked
  // vertices, only ARKit-named targets on the head.
  std::string calibration;
  bool preview = true;
  std::string renderer = "gl";  // the preview's: gl or sketch (synth/preview.h)
  bool viewer = true;           // viewer.html (synth/viewer.h), and speech.wav when there is speech
  bool strict = false;    // quality warnings (synth/quality.h) make RunSynth throw, output kept
  bool seal_lips = true;  // the head's lips held together at P, B and M (synth/lip_seal.h)
  std::filesystem::path out;
  void Check() const;  // throws facemo::UsageError naming the option
};

struct SynthSummary {
  int64_t frames = 0;
  int phones = 0;
  learn::CoartKind kind = learn::CoartKind::kDeng2006;  // the co-articulation model used
  learn::SynthesisStats speech;  // deng2006's joins (for the markers it drove)
  int learned_markers = 0;       // markers the learned model drove
  int animated_targets = 0;
  std::vector<QualityWarning> warnings;  // also on stderr and in report.md
  double jaw_open_aperture_r = 0;        // jawOpen against the lip opening; NaN without them
};
SynthSummary RunSynth(const SynthOptions& options, Progress& progress);

}  // namespace facemo::synth
