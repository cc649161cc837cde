// A learned co-articulation model beside the paper's (docs/learn.md, "trajectory model"):
// trajectory generation from context-dependent targets with their variability, after the HMM-based
// maximum-likelihood parameter generation of Tokuda et al. (ICASSP 2000) as Ling, Richmond and
// Yamagishi use it for articulatory movement (Interspeech 2010).
//
// Every phone is split into `states` equal parts of its duration. Each part of each phone in
// context holds a diagonal Gaussian over the lip frame's static coordinates and their first and
// second time derivatives, in the decorrelated coordinates of the training frames (a full-rank PCA,
// so that jaw and lips moving together are one coordinate and lip aperture another). Contexts back
// off through phonetic classes: triphone L-C+R, then the viseme classes of the neighbours
// (class(L)-C+class(R)), then the phone C, then its viseme class, then every phone; each level's
// mean and variance are shrunk towards the next coarser one with `shrinkage` pseudo-instances
// (a hierarchical MAP estimate), and the variance is floored at `variance_floor` times the global
// one. Synthesis solves, for each coordinate, the banded least-squares problem
//   minimise sum_t (W c - mu_t)^T Sigma_t^-1 (W c - mu_t)
// over the whole trajectory c, W stacking the identity, the central first difference and the
// second difference (a pentadiagonal LDL^T, O(frames)). Small variances hold a coordinate on its
// target (the lips closed at P B M); large ones let it float between its neighbours, and the
// derivative statistics carry the anticipation and carry-over the data showed.
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/labels.h"
#include "learn/contact.h"
#include "learn/lip_take.h"

namespace facemo::learn {

struct TrajectoryOptions {
  int states = 3;                // parts of a phone, each with its own statistics
  double shrinkage = 2.0;        // pseudo-instances of the coarser level in every estimate
  double variance_floor = 0.01;  // times the global variance of the coordinate
  // Minimum generation error: the static targets corrected so that generation reproduces the
  // training takes, with this ridge on the corrections (frames' squared PCA error units; 0: off).
  double mge_ridge = 0.0;
  // Throws facemo::Error naming the option and its allowed range.
  void Check() const;
};

// Sufficient statistics of one state at one context level, with equal weight per recorded
// instance: n instances, the sums of their mean feature vector and of its mean square.
struct StateStatistics {
  double n = 0;
  Eigen::VectorXd sum, sum_sq;  // 3 * dims: static, first and second derivative (per second)
};

class TrajectoryModel {
 public:
  TrajectoryOptions options;
  int dimensions = 0;     // lip coordinates (3 x markers)
  Eigen::VectorXd mean;   // of the training frames, mm
  Eigen::MatrixXd basis;  // dims x dims, orthonormal columns (PCA of the frames)
  // Statistics by context key, one entry per state. Keys: "L-C+R" (triphone), "l-C+r" (viseme
  // classes of the neighbours, lower case), "C" (phone), "=c" (its viseme class), "*" (all).
  std::map<std::string, std::vector<StateStatistics>> contexts;
  // Per phone and state, the minimum-generation-error correction added to the static mean (PCA
  // coordinates, dims); empty when mge_ridge is 0.
  std::map<std::string, std::vector<Eigen::VectorXd>> static_correction;
  int takes = 0, frames = 0;

  // Trajectories (dims x times.size(), mm) for phones with times (natural durations: the phone
  // times of a take). Phones are ARPAbet (stress digits and pause spellings normalized).
  Eigen::MatrixXd Synthesize(const std::vector<TimedLabel>& phones,
                             const std::vector<double>& times) const;
  // The same with pinned frames (see below).
  Eigen::MatrixXd Synthesize(const std::vector<TimedLabel>& phones,
                             const std::vector<double>& times,
                             const std::vector<ContactPin>* pins) const {
    return Synthesize(phones, times, nullptr, nullptr, pins);
  }
  // The same with a second opinion on the static coordinates: `prior` (dims x times.size(), mm,
  // e.g. the window model's prediction) with `prior_variance` (dims, in the PCA coordinates of
  // `basis`) enters every frame's static Gaussian as a product of experts, so that where the
  // model's own variance is small (a closure) it holds its target and elsewhere the prior leads.
  // With `pins` (learn/contact.h), each pinned frame's functionals meet their targets exactly
  // inside the solve: the frame is first moved by the least change in the metric of its
  // posterior variances (the diagonal of each coordinate's inverse system) that meets them, then
  // held there while every coordinate is solved again, so that the neighbours follow the
  // pinned frame as the model's own dynamics say (for one pin, the exact constrained optimum).
  Eigen::MatrixXd Synthesize(const std::vector<TimedLabel>& phones,
                             const std::vector<double>& times, const Eigen::MatrixXd* prior,
                             const Eigen::VectorXd* prior_variance,
                             const std::vector<ContactPin>* pins = nullptr) const;

  // The Gaussian of state `s` of phone `index` in `phones`, in PCA coordinates: mean and
  // variance of [static; first; second derivative] after back-off and shrinkage.
  void StateGaussian(const std::vector<std::string>& phones, size_t index, int s,
                     Eigen::VectorXd* mean, Eigen::VectorXd* variance) const;

  nlohmann::json ToJson() const;
  static TrajectoryModel FromJson(const nlohmann::json& j, const std::string& source);
};

TrajectoryModel LearnTrajectoryModel(const std::vector<LipTake>& takes,
                                     const TrajectoryOptions& options);

// The phone label as the model keys it: ARPAbet, stress digits dropped, pauses "sil".
std::string TrajectoryPhone(const std::string& label);

}  // namespace facemo::learn
