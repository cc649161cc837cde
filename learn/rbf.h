// Radial-basis-function regression from mocap to blendshape weights (paper Sec. VI-C; Deng et al.
// I3D 2006 "cross-mapping"): the PCA coefficients of the reference mocap frames of a pairs folder
// (docs/formats/pairs.md) to the artist's weights. f(x) = mean + sum_i c_i phi(|x - x_i| / s),
// with (Phi + lambda I) c = y - mean per weight. Kernel, scale s and lambda are chosen by the
// exact leave-one-out error (Rippa 1999: e_i = c_i / (Phi + lambda I)^-1_ii), which is reported.
// Predictions are clamped to [0, 1]. File format: docs/formats/rbf-model.md.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <istream>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace facemo::learn {

enum class RbfKernel { kGaussian, kMultiquadric, kInverseMultiquadric };
const char* RbfKernelName(RbfKernel k);

struct RbfCandidate {
  RbfKernel kernel;
  double scale = 1.0;  // as a multiple of the median distance between training inputs
  double lambda = 0.0;
  double loo_rmse = 0.0;  // over every weight of every pair, after clamping to [0, 1]
};

struct RbfModel {
  std::vector<std::string> markers;      // input markers (pairs.json), x y z each
  Eigen::VectorXd pca_mean;              // 3 x markers
  Eigen::MatrixXd pca_components;        // (3 x markers) x k
  std::vector<std::string> blendshapes;  // output names
  RbfKernel kernel = RbfKernel::kGaussian;
  double scale = 1.0;  // absolute, in PCA units
  double lambda = 0.0;
  Eigen::MatrixXd centers;       // k x n (training inputs)
  Eigen::MatrixXd coefficients;  // n x outputs
  Eigen::VectorXd output_mean;   // outputs
  double loo_rmse = 0.0;
  std::vector<RbfCandidate> candidates;  // every setting tried

  Eigen::VectorXd PredictCoefficients(const Eigen::VectorXd& pca) const;  // clamped to [0, 1]
  Eigen::VectorXd PredictMarkers(const Eigen::VectorXd& markers_mm) const;

  void Write(const std::filesystem::path& path) const;
  static RbfModel Read(const std::filesystem::path& path);
  // The same from JSON already parsed; `source` names the file in messages.
  static RbfModel FromJson(const nlohmann::json& j, const std::string& source);
};

// inputs: k x n PCA coefficients; outputs: n x m weights in [0, 1].
RbfModel FitRbf(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& outputs);

// Reads pairs.json and the artist's weights.csv of a pairs folder; every weight must be given, in
// [0, 1]. Throws facemo::Error naming the file, the row and the column.
struct PairsData {
  std::vector<std::string> markers, blendshapes, ids;
  Eigen::VectorXd pca_mean;
  Eigen::MatrixXd pca_components;
  Eigen::MatrixXd inputs;   // k x n
  Eigen::MatrixXd outputs;  // n x m
};
PairsData ReadPairs(const std::filesystem::path& folder);
// The same from pairs.json already parsed and weights.csv as a stream (`folder` names them).
PairsData ReadPairs(const nlohmann::json& pairs_json, std::istream& weights_csv,
                    const std::filesystem::path& folder);

}  // namespace facemo::learn
