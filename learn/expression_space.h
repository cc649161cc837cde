// The Phoneme-Independent Expression Eigen-Space (paper Sec. V; docs/learn.md): every
// expressive take is time-warped phone by phone onto the neutral take of the same sentence, the
// neutral frames are subtracted (the PIEMS: what the expression adds, whatever is being said),
// and the pooled signals of all expressions are reduced by EM-PCA to 3 dimensions. Each
// expression is then a set of curves in that space, kept for synthesis (patch sampling).
// File format: docs/formats/expression-space.md.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/labels.h"
#include "core/take.h"
#include "learn/em_pca.h"

namespace facemo::learn {

// Every marker of one take (positions in the head frame, mm) and its phones.
struct FaceTake {
  std::string name, sentence, expression;
  double rate_hz = 0.0;
  std::vector<std::string> markers;
  Eigen::MatrixXd frames;  // (3 x markers) x frames
  std::vector<bool> valid;
  std::vector<TimedLabel> phones;
};

// The performer's eyelid markers, left out of the space as in the paper (blinks are not
// expression).
std::vector<std::string> DefaultExcludedMarkers();

// Reads a preprocessed, aligned take folder with every marker but `exclude`.
FaceTake ReadFaceTake(const std::filesystem::path& take, const std::vector<std::string>& exclude);
// The same from a take already read from `folder`.
FaceTake FaceTakeFromTake(const Take& take, const std::filesystem::path& folder,
                          const std::vector<std::string>& exclude);

// Frame times of `neutral` mapped into `expressive` by the piecewise-linear warp through the
// starts and ends of their non-pause phones, paired by the longest common subsequence (readings
// may differ by a pronunciation variant). Throws facemo::Error when more than 10 % of them (at
// least 2) are not shared.
std::vector<double> WarpTimes(const std::vector<TimedLabel>& neutral,
                              const std::vector<TimedLabel>& expressive, double neutral_rate_hz,
                              int64_t neutral_frames, double neutral_duration_s,
                              double expressive_duration_s);

struct ExpressionCurve {
  std::string take;              // the expressive take it came from
  Eigen::MatrixXd coefficients;  // 3 x frames (the neutral take's frame times)
};

struct ExpressionSeparation {
  // Frames of held-out sentences classified by the nearest expression mean (Mahalanobis with the
  // pooled within-expression covariance), leave-one-sentence-out.
  double frame_accuracy = 0.0;
  std::map<std::string, Eigen::Vector3d> means;
  double fisher_ratio = 0.0;  // trace(between) / trace(within)
  int sentences = 0;
};

class ExpressionSpace {
 public:
  std::vector<std::string> markers;
  double rate_hz = 0.0;
  Pca pca;  // 3 components of the PIEMS
  std::map<std::string, std::vector<ExpressionCurve>> expressions;
  ExpressionSeparation separation;
  std::vector<std::string> skipped;  // takes left out, with the reason

  // Marker displacements from neutral (3 x markers values, mm) at a point of the space.
  Eigen::VectorXd Displacement(const Eigen::VectorXd& c) const { return pca.Reconstruct(c); }

  void Write(const std::filesystem::path& path) const;  // JSON, atomic
  static ExpressionSpace Read(const std::filesystem::path& path);
  // The same from JSON already parsed; `source` names the file in messages.
  static ExpressionSpace FromJson(const nlohmann::json& j, const std::string& source);
};

struct ExpressionOptions {
  int dimensions = 3;
};

// takes: every take of the session; those of each sentence are matched by `sentence`.
ExpressionSpace LearnExpressionSpace(const std::vector<FaceTake>& takes,
                                     const ExpressionOptions& options = {});

}  // namespace facemo::learn
