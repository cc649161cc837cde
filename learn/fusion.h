// The fusion model (docs/learn.md, "fusion model"): the window model's prediction and the
// trajectory model's context-dependent targets as a product of experts inside the trajectory
// model's maximum-likelihood generation. Every frame's static Gaussian is multiplied by a
// Gaussian centred on the window model's prediction whose variance is the window model's own
// residual variance on the training takes times `kappa`; the first and second derivative
// statistics stay the trajectory model's. Where the trajectory model is sure (a small variance:
// the lips at P B M) its target holds; where it is not, the window model leads.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/labels.h"
#include "learn/lip_take.h"
#include "learn/trajectory.h"
#include "learn/window.h"

namespace facemo::learn {

struct FusionModel {
  TrajectoryModel trajectory;
  WindowModel window;
  double kappa = 1.0;
  // kappa x the window model's mean squared residual on its training frames, per coordinate of
  // the trajectory model's PCA basis (mm^2).
  Eigen::VectorXd window_variance;

  // With `pins`, their frames meet their targets inside the generation (learn/trajectory.h).
  Eigen::MatrixXd Synthesize(const std::vector<TimedLabel>& phones,
                             const std::vector<double>& times,
                             const std::vector<ContactPin>* pins = nullptr) const;
  nlohmann::json ToJson() const;
  static FusionModel FromJson(const nlohmann::json& j, const std::string& source);
};

// Learns both models on `takes` (same coordinates) and the window model's residual variance.
FusionModel LearnFusionModel(const std::vector<LipTake>& takes, const TrajectoryOptions& trajectory,
                             const WindowOptions& window, double kappa);
// The same from models already learned on `takes`.
FusionModel FuseModels(const std::vector<LipTake>& takes, TrajectoryModel trajectory,
                       WindowModel window, double kappa);

}  // namespace facemo::learn
