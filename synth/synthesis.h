// Expressive speech motion (paper Sec. VI-A/B, Algorithm 2): neutral speech from phones with times
// by the learned co-articulation curves over the key visemes (Algorithm 1), an expression signal
// grown by patch-based sampling (Liang et al. 2001) from the expression's curves in the PIEES,
// blended on the marker level with an intensity curve: final(t) = speech(t) + I(t) expr(t).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/labels.h"
#include "learn/coart_file.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/rbf.h"

namespace facemo::synth {

// Marker trajectories of neutral speech: (3 x key-viseme markers) x frames at rate_hz, frame k at
// k / rate_hz. Phones whose viseme class was never seen take the silence key. Throws
// facemo::Error when neither exists.
struct SpeechResult {
  Eigen::MatrixXd markers_mm;
  learn::SynthesisStats stats;
  std::vector<std::string> missing_visemes;  // phones that fell back to the silence key
  int learned_markers = 0;                   // markers the learned model drove
};
SpeechResult SynthesizeSpeech(const learn::CoarticulationModel& coart,
                              const learn::KeyVisemes& keys, const std::vector<TimedLabel>& phones,
                              double rate_hz, int64_t frames);
// The same with the co-articulation model of `kind` from coart.json: a learned model (trajectory,
// window) drives the markers it was learned on, the paper's model the others.
SpeechResult SynthesizeSpeech(const learn::CoartFile& coart, learn::CoartKind kind,
                              const learn::KeyVisemes& keys, const std::vector<TimedLabel>& phones,
                              double rate_hz, int64_t frames);

struct PatchOptions {
  int patch = 30;           // samples per patch
  int boundary = 5;         // boundary zone
  double tolerance = 0.03;  // relative to the boundary zone's RMS magnitude (Liang et al.)
  double relax = 1.5;       // tolerance factor when no candidate qualifies
  uint64_t seed = 1;
};

struct PatchStats {
  int patches = 0;
  int relaxations = 0;  // times the tolerance had to grow
  double max_tolerance = 0.0;
};

// A curve of `frames` samples (dimensions x frames) grown from the finite stretches of `inputs`.
Eigen::MatrixXd PatchSample(const std::vector<Eigen::MatrixXd>& inputs, int64_t frames,
                            const PatchOptions& options, PatchStats* stats = nullptr);

// The expression's marker displacements for `markers` (those absent from the space, such as the
// eyelids, stay 0): (3 x markers.size()) x frames.
Eigen::MatrixXd ExpressionDisplacements(const learn::ExpressionSpace& space,
                                        const std::string& expression,
                                        const std::vector<std::string>& markers, int64_t frames,
                                        const PatchOptions& options, PatchStats* stats = nullptr,
                                        Eigen::MatrixXd* curve = nullptr);

// Blendshape weights (outputs x frames, in [0, 1]) of marker trajectories through an RBF model
// (paper Sec. VI-C). The model's markers are looked up by label in `markers`; throws
// facemo::Error naming a marker the synthesis does not have.
Eigen::MatrixXd BlendshapeWeights(const learn::RbfModel& rbf,
                                  const std::vector<std::string>& markers,
                                  const Eigen::MatrixXd& markers_mm);

}  // namespace facemo::synth
