// Speech co-articulation (paper Sec. IV; docs/learn.md): the ten lip markers of neutral
// takes (30-D frames), reduced by EM-PCA to 5 dimensions; phoneme samples at the middle of each
// phone; for every diphone and triphone of the corpus, each frame of its span written as a
// non-negative mix of its phonemes' samples (Eq. 1-2, 5-6) and the mixing weights fitted by
// polynomials of the normalized time (Eq. 3-4), the degree chosen by cost (Eq. 7-9) and by
// cross-validation. The model synthesises by Algorithm 1 (greedy triphone/diphone concatenation,
// the rational G^n blend of Eq. 10 on triphone overlaps, cosine where no model exists).
// File format: docs/formats/coart-model.md.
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
#include "learn/lip_take.h"

namespace facemo::learn {

struct CoartOptions {
  int dimensions = 5;
  std::vector<int> degrees = {1, 2, 3, 4, 5, 6, 7, 8};
  std::vector<double> lambdas = {0.0, 1e-5, 5e-5, 1e-4};  // the paper's Fig. 9
  int folds = 5;       // cross-validation over each model's instances
  int degree = 0;      // > 0: use this degree instead of choosing
  double lambda = -1;  // >= 0: use this lambda instead of choosing
};

// A fitted diphone (2 phones) or triphone (3) model.
struct CurveModel {
  std::vector<std::string> phones;
  int instances = 0;                          // recorded segments
  int points = 0;                             // frames over all segments
  std::vector<Eigen::VectorXd> coefficients;  // per phone position: polynomial, constant first
  double weight_rmse = 0.0;                   // polynomial against the NNLS weights
  double frame_rmse = 0.0;                    // NNLS mix against the frames (5-D), model-free
  // The (t, weights) scatter the curves were fitted to (kept for plots, not saved).
  std::vector<double> t;
  std::vector<Eigen::VectorXd> weights;

  double Weight(int position, double time) const;
};

struct DegreeSelection {
  std::vector<int> degrees;
  std::vector<double> lambdas;
  std::vector<std::vector<double>> cost;      // [lambda][degree]: Eq. 7-9 on the training data
  std::vector<std::vector<double>> cv_error;  // [lambda][degree]: held-out squared weight error
  int chosen_degree = 3;
  double chosen_lambda = 0.0;
  std::string rule;  // how the choice was made
};

struct PhoneSample {
  Eigen::VectorXd mean;  // PCA coefficients: the phone's mean sample (its key shape)
  int count = 0;
};

struct SynthesisStats {
  int triphones = 0, diphones = 0, cosine = 0;
};

class CoarticulationModel {
 public:
  std::vector<std::string> lip_markers;
  Pca pca;
  DegreeSelection selection;
  std::map<std::string, PhoneSample> samples;   // by phone
  std::map<std::string, CurveModel> diphones;   // key "A B"
  std::map<std::string, CurveModel> triphones;  // key "A B C"
  // Models fitted to fewer recorded segments than this are not used by Synthesize (a curve
  // fitted to one segment follows that segment's noise); the next shorter model is used instead.
  int min_instances_diphone = 2;
  int min_instances_triphone = 3;
  double blend_lambda = 0.5;  // Eq. 10's lambda and n for triphone overlaps
  int blend_n = 2;
  int neutral_takes = 0;
  int frames = 0;

  // Trajectories (key dimension x times.size()) for phones with times, where keys[i] is the key
  // shape of phones[i]: PCA coefficients, or any linear representation of the shape whose origin
  // is the PCA mean (for example whole-face marker offsets from the neutral mean face; the
  // weights are learned on the lips and applied to the whole key). Times outside the first and
  // last phone middles hold the end key shapes.
  Eigen::MatrixXd Synthesize(const std::vector<TimedLabel>& phones,
                             const std::vector<Eigen::VectorXd>& keys,
                             const std::vector<double>& times,
                             SynthesisStats* stats = nullptr) const;

  void Write(const std::filesystem::path& path) const;  // JSON, atomic
  nlohmann::ordered_json ToJson() const;                // the file's content, version 1
  // Reads version 1 and the deng2006 part of version 2 (learn/coart_file.h).
  static CoarticulationModel Read(const std::filesystem::path& path);
  // The same from JSON already parsed; `source` names the file in messages.
  static CoarticulationModel FromJson(const nlohmann::json& j, const std::string& source);
};

CoarticulationModel LearnCoarticulation(const std::vector<LipTake>& neutral_takes,
                                        const CoartOptions& options);

// Eq. 10: b(t) = l (1-t)^(n+1) / (l (1-t)^(n+1) + (1-l) t^(n+1)).
double RationalBlend(double t, double lambda, int n);

// Middle-of-phone samples of a take in the model's coefficients (one per phone; NaN where the
// frames around the middle are missing), and the coefficient trajectory of every frame.
struct ProjectedTake {
  Eigen::MatrixXd coefficients;  // dimensions x frames (NaN columns for invalid frames)
  std::vector<Eigen::VectorXd> phone_samples;
  std::vector<double> phone_middles_s;
};
ProjectedTake Project(const Pca& pca, const LipTake& take);

// Held-out evaluation: the take's own phoneme samples joined by the learned curves, by linear
// and by cosine interpolation, against its recorded frames from the first to the last phone
// middle. RMSE over the coefficient vectors and over the 30-D marker positions (mm).
struct ReconstructionError {
  double learned_coeff = 0, linear_coeff = 0, cosine_coeff = 0;
  double learned_mm = 0, linear_mm = 0, cosine_mm = 0;
  int frames = 0;
  SynthesisStats stats;
};
ReconstructionError EvaluateReconstruction(const CoarticulationModel& model,
                                           const std::vector<LipTake>& takes);

}  // namespace facemo::learn
