#include "synth/retarget_recovery.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "synth/quality.h"

namespace facemo::synth {

Eigen::MatrixXd PerformedMarkers(const FaceMeshGeometry& g, const MarkerVertices& map,
                                 const KnownPerformance& truth, double noise_mm, uint64_t seed,
                                 std::vector<std::string>* labels, Eigen::VectorXd* rest_mm) {
  std::vector<int> vertex;
  labels->clear();
  for (const auto& [label, v] : map.vertices) {
    labels->push_back(label);
    vertex.push_back(v);
  }
  // Each face target's row in the truth (-1: not in the performance).
  std::vector<Eigen::Index> row_of_target;
  for (const auto& t : g.target_names) {
    const auto it = std::find(truth.names.begin(), truth.names.end(), t);
    row_of_target.push_back(it == truth.names.end() ? -1 : it - truth.names.begin());
  }
  const Eigen::Index frames = truth.weights.cols(), m = static_cast<Eigen::Index>(labels->size());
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
  rest_mm->resize(3 * m);
  for (Eigen::Index k = 0; k < m; ++k)
    rest_mm->segment<3>(3 * k) = marker(k, Eigen::VectorXd::Zero(truth.weights.rows()));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, noise_mm);
  Eigen::MatrixXd markers(3 * m, frames);
  for (Eigen::Index f = 0; f < frames; ++f) {
    for (Eigen::Index k = 0; k < m; ++k) {
      const Eigen::Vector3d p = marker(k, truth.weights.col(f));
      for (int a = 0; a < 3; ++a) markers(3 * k + a, f) = p(a) + noise(rng);
    }
  }
  return markers;
}

KnownPerformance ActedRom(const std::vector<learn::RomPose>& poses,
                          const std::vector<std::string>& names, double rate_hz, uint64_t seed,
                          std::vector<TimedLabel>* labels) {
  constexpr double kEase = 0.25, kHold = 0.6, kRest = 0.3;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> level(0.85, 1.0);
  const double per_pose = 2 * kEase + kHold + kRest;
  const auto frames = static_cast<Eigen::Index>(
      std::ceil((kRest + per_pose * static_cast<double>(poses.size())) * rate_hz));
  KnownPerformance k{names, Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(names.size()), frames),
                     rate_hz};
  auto ease = [](double u) {
    u = std::clamp(u, 0.0, 1.0);
    return u * u * (3 - 2 * u);
  };
  labels->clear();
  double t0 = kRest;
  for (const auto& p : poses) {
    const double a = level(rng), start = t0, end = t0 + 2 * kEase + kHold;
    labels->push_back({start, end, p.name});
    for (Eigen::Index f = 0; f < frames; ++f) {
      const double t = static_cast<double>(f) / rate_hz;
      if (t < start || t > end) continue;
      const double e = a * ease((t - start) / kEase) * ease((end - t) / kEase);
      for (const auto& [shape, w] : p.shapes) {
        const auto it = std::find(names.begin(), names.end(), shape);
        if (it != names.end()) k.weights(it - names.begin(), f) += e * w;
      }
    }
    t0 = end + kRest;
  }
  return k;
}

MarkerTrajectories AsTrajectories(const std::vector<std::string>& labels,
                                  const Eigen::MatrixXd& markers_mm, double rate_hz) {
  MarkerTrajectories m;
  m.labels = labels;
  m.rate_hz = rate_hz;
  m.Resize(markers_mm.cols());
  for (int64_t f = 0; f < m.frame_count; ++f) {
    for (int k = 0; k < m.marker_count(); ++k) {
      const Eigen::Vector3d p = markers_mm.block<3, 1>(3 * k, f);
      if (!p.allFinite()) continue;
      m.set_position(f, k, p.cast<float>());
      m.flags[m.sample_index(f, k)] = 0;
    }
  }
  return m;
}

RecoveryResult ScoreRecovery(const FaceFit& fit, const Eigen::MatrixXd& w,
                             const KnownPerformance& truth) {
  const std::vector<std::string>& names = truth.names;
  const Eigen::Index frames = truth.weights.cols();
  RecoveryResult r;
  r.frames = frames;
  // The solved weights in the performance's order (a name the fit does not have stays 0).
  Eigen::MatrixXd solved = Eigen::MatrixXd::Zero(truth.weights.rows(), frames);
  for (size_t t = 0; t < fit.targets.size(); ++t) {
    const auto it = std::find(names.begin(), names.end(), fit.targets[t]);
    if (it != names.end()) solved.row(it - names.begin()) = w.row(static_cast<Eigen::Index>(t));
  }
  r.weight_rmse =
      std::sqrt((solved - truth.weights).squaredNorm() / static_cast<double>(solved.size()));
  auto row = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) - names.begin();
  };
  for (const auto& [a, b] : AntagonisticPairs(names))
    r.both_active =
        std::max(r.both_active, solved.row(row(a)).cwiseMin(solved.row(row(b))).maxCoeff());
  if (row("jawOpen") < static_cast<Eigen::Index>(names.size())) {
    r.jaw_open_corr = Correlation(truth.weights.row(row("jawOpen")).transpose(),
                                  solved.row(row("jawOpen")).transpose());
  }
  // The shapes the performance never uses, and every target of the fit the truth does not name.
  Eigen::VectorXd unused = Eigen::VectorXd::Zero(frames);
  for (Eigen::Index b = 0; b < solved.rows(); ++b)
    if (truth.weights.row(b).maxCoeff() <= 0) unused = unused.cwiseMax(solved.row(b).transpose());
  for (size_t t = 0; t < fit.targets.size(); ++t)
    if (std::find(names.begin(), names.end(), fit.targets[t]) == names.end())
      unused = unused.cwiseMax(w.row(static_cast<Eigen::Index>(t)).transpose());
  r.unused_max = unused.maxCoeff();
  r.unused_above_share =
      static_cast<double>((unused.array() > 0.1).count()) / static_cast<double>(frames);
  return r;
}

RecoveryResult EvaluateRecovery(const FaceMeshGeometry& performer,
                                const MarkerVertices& performer_map, const FaceMeshGeometry& head,
                                const MarkerVertices& head_map, const KnownPerformance& truth,
                                double noise_mm, uint64_t seed, const FitOptions& options) {
  std::vector<std::string> labels;
  Eigen::VectorXd rest;
  const Eigen::MatrixXd markers =
      PerformedMarkers(performer, performer_map, truth, noise_mm, seed, &labels, &rest);
  const FaceFit fit = PrepareFaceFit(head, head_map, labels, rest, options);
  FitStats stats;
  const auto start = std::chrono::steady_clock::now();
  const Eigen::MatrixXd w = FitFaceWeights(fit, markers, truth.rate_hz, &stats);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  RecoveryResult r = ScoreRecovery(fit, w, truth);
  r.seconds = seconds;
  r.marker_rmse_mm = stats.rms_residual_mm;
  return r;
}

RecoveryResult EvaluateRecovery(const FaceMeshGeometry& g, const MarkerVertices& map,
                                const std::vector<std::string>& names, const Eigen::MatrixXd& truth,
                                double rate_hz, double noise_mm, uint64_t seed,
                                const FitOptions& options) {
  return EvaluateRecovery(g, map, g, map, KnownPerformance{names, truth, rate_hz}, noise_mm, seed,
                          options);
}

}  // namespace facemo::synth
