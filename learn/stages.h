// The learn stage as typed calls (docs/learn.md): each subcommand of facemo-learn is an options
// struct with Check() and a Run function that reads a session (or a pairs folder), learns, and
// writes the model folder whole or not at all (core/output_folder.h): the model file, its card,
// its plots. The executable only parses flags into these and prints what they return.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/take.h"
#include "learn/coart_file.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/rbf.h"

namespace facemo::learn {

// The markers that move with speech, which the learned co-articulation model drives: every
// marker of the take but the rigid ones normalization fitted the head frame to (take.json
// normalize.template_mm: still in the head frame) and DefaultExcludedMarkers (the eyelids: blinks
// are not speech).
std::vector<std::string> SpeechMarkers(const Take& take);

struct LearnCoartOptions {
  std::filesystem::path session, out;  // aligned takes; the model folder to create
  // The markers the models are chosen on and deng2006 learns; empty: those of DefaultLipMarkers()
  // the takes have (an EMA import has four), at least one.
  std::vector<std::string> lip_markers;
  int holdout = 0;  // the last N neutral takes held out and scored (deng2006's reconstruction)
  CoartOptions coart;
  int min_diphone = 2, min_triphone = 3;  // deng2006's segments per model used in synthesis
  // "auto": chosen by cross-validation on the training takes (SelectCoartModel); or the kind
  // (deng2006, trajectory, window, fusion).
  std::string model = "auto";
  void Check() const;  // throws facemo::UsageError naming the option
};
struct LearnCoartSummary {
  CoartFile file;
  std::vector<std::string> train, held_out;
  std::optional<ReconstructionError> reconstruction;
  std::string contacts_warning;  // the lip contacts' fallback (no P, B or M), when it happened
};
// OUT/coart.json, OUT/coart-card.md, OUT/plots/.
LearnCoartSummary RunLearnCoart(const LearnCoartOptions& options, Progress& progress);

struct LearnExpressionOptions {
  std::filesystem::path session, out;
  std::vector<std::string> exclude_markers = DefaultExcludedMarkers();
  ExpressionOptions expression;
  void Check() const;
};
// OUT/expression-space.json, OUT/expr-card.md, OUT/plots/expression_curves.png.
ExpressionSpace RunLearnExpression(const LearnExpressionOptions& options, Progress& progress);

struct LearnVisemesOptions {
  std::filesystem::path session, out;
  std::filesystem::path table;  // phoneme-to-viseme table; empty: the default
  void Check() const;
};
// OUT/key-visemes.json, OUT/visemes.txt, OUT/visemes-card.md.
KeyVisemes RunLearnVisemes(const LearnVisemesOptions& options, Progress& progress);

struct LearnRbfOptions {
  std::filesystem::path pairs, out;
  void Check() const;
};
struct LearnRbfSummary {
  RbfModel model;
  double mean_baseline_rmse = 0, nearest_baseline_rmse = 0;  // leave-one-out, like the model's
};
// OUT/rbf.json, OUT/rbf-card.md.
LearnRbfSummary RunLearnRbf(const LearnRbfOptions& options, Progress& progress);

}  // namespace facemo::learn
