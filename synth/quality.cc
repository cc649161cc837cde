#include "synth/quality.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/numbers.h"

namespace facemo::synth {
namespace {

// Shapes that move the same part in opposite directions (ARKit-52): a fit that raises both
// cancels one against the other, which reproduces markers but no animator can edit.
constexpr const char* kAntagonists[][2] = {
    {"jawLeft", "jawRight"},
    {"mouthLeft", "mouthRight"},
    {"mouthPucker", "mouthStretchLeft"},
    {"mouthPucker", "mouthStretchRight"},
    {"mouthSmileLeft", "mouthFrownLeft"},
    {"mouthSmileRight", "mouthFrownRight"},
    {"mouthRollUpper", "mouthShrugUpper"},
    {"mouthRollLower", "mouthShrugLower"},
    {"browDownLeft", "browOuterUpLeft"},
    {"browDownRight", "browOuterUpRight"},
    {"eyeBlinkLeft", "eyeWideLeft"},
    {"eyeBlinkRight", "eyeWideRight"},
};

std::string Time(double s) { return FormatFixed(s, 2) + " s"; }

}  // namespace

double Correlation(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  const Eigen::VectorXd xc = x.array() - x.mean(), yc = y.array() - y.mean();
  const double den = std::sqrt(xc.squaredNorm() * yc.squaredNorm());
  return den > 0 ? xc.dot(yc) / den : 0.0;
}

std::vector<std::pair<std::string, std::string>> AntagonisticPairs(
    const std::vector<std::string>& names) {
  std::vector<std::pair<std::string, std::string>> out;
  auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  for (const auto& p : kAntagonists)
    if (has(p[0]) && has(p[1])) out.emplace_back(p[0], p[1]);
  return out;
}

std::vector<std::pair<std::string, std::string>> MirroredPairs(
    const std::vector<std::string>& names) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& n : names) {
    const size_t at = n.rfind("Left");
    if (at == std::string::npos || at + 4 != n.size()) continue;
    const std::string right = n.substr(0, at) + "Right";
    if (std::find(names.begin(), names.end(), right) != names.end()) out.emplace_back(n, right);
  }
  return out;
}

std::vector<QualityWarning> CheckWeights(const std::vector<std::string>& names,
                                         const Eigen::MatrixXd& weights, double rate_hz,
                                         const QualityLimits& limits) {
  std::vector<QualityWarning> out;
  std::map<std::string, Eigen::Index> row;
  for (size_t b = 0; b < names.size() && static_cast<Eigen::Index>(b) < weights.rows(); ++b)
    row[names[b]] = static_cast<Eigen::Index>(b);
  const double frames = static_cast<double>(weights.cols());
  for (const auto& [a, b] : AntagonisticPairs(names)) {
    const Eigen::VectorXd both = weights.row(row[a]).cwiseMin(weights.row(row[b])).transpose();
    const Eigen::Index n = (both.array() >= limits.both_high).count();
    if (n == 0) continue;
    Eigen::Index worst = 0;
    both.maxCoeff(&worst);
    out.push_back({"antagonistic",
                   a + " and " + b + " both at " + FormatFixed(limits.both_high, 2) +
                       " or more in " + std::to_string(n) + " of " +
                       std::to_string(weights.cols()) + " frames (" +
                       FormatFixed(weights(row[a], worst), 2) + " and " +
                       FormatFixed(weights(row[b], worst), 2) + " at " + Time(worst / rate_hz) +
                       "): opposite shapes cancelling; the face mapping needs priors (an RBF "
                       "model, facemo-learn rbf) or a better marker-vertex map"});
  }
  for (const auto& [l, r] : MirroredPairs(names)) {
    const Eigen::VectorXd gap = (weights.row(row[l]) - weights.row(row[r])).cwiseAbs().transpose();
    Eigen::Index worst = 0;
    if (frames == 0 || gap.maxCoeff(&worst) <= limits.lopsided) continue;
    const Eigen::Index n = (gap.array() > limits.lopsided).count();
    out.push_back({"lopsided", l + " " + FormatFixed(weights(row[l], worst), 2) + " against " + r +
                                   " " + FormatFixed(weights(row[r], worst), 2) + " at " +
                                   Time(worst / rate_hz) + " (apart by more than " +
                                   FormatFixed(limits.lopsided, 2) + " in " + std::to_string(n) +
                                   " frames): a lopsided face; check the marker-vertex "
                                   "map and which markers the data has"});
  }
  return out;
}

std::vector<QualityWarning> CheckFaceFit(const FaceFitQuality& fit, const QualityLimits& limits) {
  std::vector<QualityWarning> out;
  if (!fit.fitted) return out;
  if (fit.marked_vertices < limits.min_marked_vertices)
    out.push_back(
        {"few-markers", "the face is fitted at " + std::to_string(fit.marked_vertices) +
                            " marked vertices (fewer than " +
                            std::to_string(limits.min_marked_vertices) +
                            "): too few to place both lips, the mouth corners and the jaw; the "
                            "weights of the rest of the face are guesses"});
  if (fit.rest_alignment_mm > limits.max_rest_alignment_mm)
    out.push_back({"rest-alignment",
                   "the markers' rest shape aligns with the face's to " +
                       FormatFixed(fit.rest_alignment_mm, 2) + " mm RMS (above " +
                       FormatFixed(limits.max_rest_alignment_mm, 1) +
                       " mm): the marker-vertex map or the face does not match the speaker"});
  if (fit.fit_residual_mm > limits.max_fit_residual_mm)
    out.push_back({"fit-residual", "the face's targets reproduce the markers to " +
                                       FormatFixed(fit.fit_residual_mm, 2) +
                                       " mm RMS only (above " +
                                       FormatFixed(limits.max_fit_residual_mm, 1) +
                                       " mm): the face lacks shapes for what the markers do"});
  return out;
}

}  // namespace facemo::synth
