#include "synth/retarget_recovery.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "synth/quality.h"

namespace facemo::synth {

RecoveryResult EvaluateRecovery(const FaceMeshGeometry& g, const MarkerVertices& map,
                                const std::vector<std::string>& names, const Eigen::MatrixXd& truth,
                                double rate_hz, double noise_mm, uint64_t seed,
                                const FitOptions& options) {
  std::vector<std::string> labels;
  std::vector<int> vertex;
  for (const auto& [label, v] : map.vertices) {
    labels.push_back(label);
    vertex.push_back(v);
  }
  // Each face target's row in `truth` (-1: not in the performance).
  std::vector<Eigen::Index> row_of_target;
  for (const auto& t : g.target_names) {
    const auto it = std::find(names.begin(), names.end(), t);
    row_of_target.push_back(it == names.end() ? -1 : it - names.begin());
  }
  const Eigen::Index frames = truth.cols(), m = static_cast<Eigen::Index>(labels.size());
  // The face in its own units (metres for glTF), the markers in mm, turned and moved.
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.1, 1, 0.3).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(3, 40, -12);
  auto marker = [&](Eigen::Index k, const Eigen::VectorXd& w) {
    const int v = vertex[static_cast<size_t>(k)];
    Eigen::Vector3d p = g.rest.row(v).transpose().cast<double>();
    for (size_t t = 0; t < g.target_names.size(); ++t)
      if (row_of_target[t] >= 0 && v < g.deltas[t].rows())
        p += w(row_of_target[t]) * g.deltas[t].row(v).transpose().cast<double>();
    return Eigen::Vector3d(rot * (1000.0 * p) + shift);
  };
  Eigen::VectorXd rest(3 * m);
  for (Eigen::Index k = 0; k < m; ++k)
    rest.segment<3>(3 * k) = marker(k, Eigen::VectorXd::Zero(truth.rows()));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, noise_mm);
  Eigen::MatrixXd markers(3 * m, frames);
  for (Eigen::Index f = 0; f < frames; ++f) {
    for (Eigen::Index k = 0; k < m; ++k) {
      const Eigen::Vector3d p = marker(k, truth.col(f));
      for (int a = 0; a < 3; ++a) markers(3 * k + a, f) = p(a) + noise(rng);
    }
  }
  const FaceFit fit = PrepareFaceFit(g, map, labels, rest, options);
  FitStats stats;
  const auto start = std::chrono::steady_clock::now();
  const Eigen::MatrixXd w = FitFaceWeights(fit, markers, rate_hz, &stats);
  RecoveryResult r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.frames = frames;
  r.marker_rmse_mm = stats.rms_residual_mm;
  // The solved weights in the performance's order (a name the fit does not have stays 0).
  Eigen::MatrixXd solved = Eigen::MatrixXd::Zero(truth.rows(), frames);
  for (size_t t = 0; t < fit.targets.size(); ++t) {
    const auto it = std::find(names.begin(), names.end(), fit.targets[t]);
    if (it != names.end()) solved.row(it - names.begin()) = w.row(static_cast<Eigen::Index>(t));
  }
  r.weight_rmse = std::sqrt((solved - truth).squaredNorm() / static_cast<double>(solved.size()));
  auto row = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) - names.begin();
  };
  for (const auto& [a, b] : AntagonisticPairs(names))
    r.both_active =
        std::max(r.both_active, solved.row(row(a)).cwiseMin(solved.row(row(b))).maxCoeff());
  if (row("jawOpen") < static_cast<Eigen::Index>(names.size())) {
    r.jaw_open_corr =
        Correlation(truth.row(row("jawOpen")).transpose(), solved.row(row("jawOpen")).transpose());
  }
  return r;
}

}  // namespace facemo::synth
