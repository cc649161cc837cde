// Which co-articulation model a speaker gets (docs/learn.md, "Choosing the model"): the paper's
// curves (deng2006), the trajectory model, the window model or their fusion, with the trajectory
// model's shrinkage, the window model's ridge and the fusion's kappa, whichever predicts held-out
// training takes best.
// Selection sees only the takes it is given: `facemo-learn coart` gives it the session's neutral
// takes, `facemo-eval` each fold's train takes (never the test take).
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "learn/coarticulation.h"
#include "learn/fusion.h"
#include "learn/lip_take.h"
#include "learn/trajectory.h"
#include "learn/window.h"

namespace facemo::learn {

enum class CoartKind { kDeng2006, kTrajectory, kWindow, kFusion };
const char* CoartKindName(CoartKind kind);  // "deng2006", "trajectory", "window", "fusion"
std::optional<CoartKind> CoartKindFromName(const std::string& name);

// The paper's model (Algorithm 1) over key shapes: the phones of `phones` that have a key shape
// (the others are left out and interpolated across), trajectories at `times`.
Eigen::MatrixXd SynthesizeOverKeyShapes(const CoarticulationModel& model,
                                        const std::vector<TimedLabel>& phones,
                                        const KeyShapes& keys, const std::vector<double>& times,
                                        SynthesisStats* stats = nullptr);

// Over the take's frames from its first to its last phone middle (valid in the recording, finite
// in `synthesized`): the sum of the mean over sensors of the squared distance and those frames
// (RMSE = sqrt(position_sq / frames)), and the same of the velocities (mm/s) over
// kSelectionVelocityStepS between such frames, and those pairs. Over 10 ms rather than one frame
// (one frame at 100 Hz, five at MOCHA's 500 Hz): frame-to-frame differences at a high rate are
// the sensor's noise (155 mm/s for every method on MOCHA), which would drown the comparison.
struct SpanError {
  double position_sq = 0, frames = 0;
  double velocity_sq = 0, velocity_pairs = 0;
};
SpanError SpanSquaredError(const LipTake& truth, const Eigen::MatrixXd& synthesized);

// The selection's score of a candidate: sqrt(position MSE + (tau x velocity RMSE)^2) with tau =
// kSelectionVelocityWeightS, a Sobolev-type error of the trajectory, so that of two candidates
// that place the lips equally well the one that does not jitter is chosen (an animator sees both).
// 10 ms: a velocity error of 30 mm/s weighs as 0.3 mm of position error.
inline constexpr double kSelectionVelocityWeightS = 0.01;
inline constexpr double kSelectionVelocityStepS = 0.01;

// A candidate's held-out position RMSE (mm), velocity RMSE (mm/s) and score (mm).
struct CandidateScore {
  double rmse_mm = 0, velocity_rmse_mm_s = 0, score_mm = 0;
};

inline constexpr double kTrajectoryShrinkages[] = {0.25, 1.0, 4.0};
inline constexpr double kWindowRidges[] = {10.0, 100.0, 1000.0};
inline constexpr double kFusionKappas[] = {0.5, 1.0, 2.0};
// The minimum-generation-error ridge tried with the best shrinkage (held-out RMSE flat over 0.1 to
// 3 on XRMB, Haskins and the performer, measured).
inline constexpr double kTrajectoryMgeRidge = 0.3;

struct CoartSelection {
  CoartKind kind = CoartKind::kDeng2006;
  TrajectoryOptions trajectory;  // the best trajectory variant's options
  WindowOptions window;          // the best window variant's
  double fusion_kappa = 1.0;     // the best fusion of those two
  // Each candidate's held-out errors by name: "deng2006", "trajectory(shrinkage S)",
  // "window(ridge R)", "fusion(kappa K)". The lowest score chooses.
  std::map<std::string, CandidateScore> cv;
  std::string folds;  // how the takes were split
};

// Cross-validation over `takes`: 5 folds by take (fewer when there are fewer takes); a single take
// is split into up to 5 contiguous stretches of its phones, each held out in turn. The trajectory
// model's shrinkage is tuned (kTrajectoryShrinkages) only with 5 or more takes (the stretches of
// one take share too few contexts to rank it), the window model's ridge (kWindowRidges) always;
// then the best shrinkage with minimum-generation-error targets (kTrajectoryMgeRidge); then the
// fusion of the best trajectory and window variants with each of kFusionKappas, over the same
// folds and the models already learned. Every choice is by the score (kSelectionVelocityWeightS).
// deng2006 is scored over the fold's phone-middle key shapes with `min_diphone` / `min_triphone`
// instances per model.
CoartSelection SelectCoartModel(const std::vector<LipTake>& takes, const CoartOptions& options,
                                int min_diphone, int min_triphone);

}  // namespace facemo::learn
