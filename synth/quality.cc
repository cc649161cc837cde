#include "synth/quality.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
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

// Shapes that neither speech nor the four expressions use: when one carries the motion, the
// markers are explained by the wrong shape (the speaker's and the head's shapes disagree).
constexpr const char* kForeign[] = {"jawForward", "mouthDimpleLeft", "mouthDimpleRight",
                                    "cheekPuff",  "mouthShrugUpper", "mouthShrugLower",
                                    "tongueOut",  "mouthLeft",       "mouthRight"};

std::string Time(double s) { return FormatFixed(s, 2) + " s"; }
std::string Percent(double share) { return FormatFixed(100 * share, 0) + " %"; }
const char* kCalibrate =
    "calibrate the speaker with a ROM take (facemo-learn rom, then --calibration)";

}  // namespace

std::string WarningsMarkdown(const std::vector<QualityWarning>& warnings) {
  if (warnings.empty()) return "";
  std::string md = "**Quality warnings** (docs/synth.md; `--strict` makes them exit 1):\n\n";
  for (const auto& w : warnings) md += "- **" + w.code + "**: " + w.message + "\n";
  return md + "\n";
}

void ThrowIfStrict(bool strict, const std::string& out,
                   const std::vector<QualityWarning>& warnings) {
  if (strict && !warnings.empty())
    throw Error(out + ": --strict and quality warnings (" + std::to_string(warnings.size()) +
                ", the first " + warnings.front().code + "); the output is kept for inspection");
}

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
  if (frames == 0) return out;
  // The largest weight of each frame.
  std::vector<Eigen::Index> top(static_cast<size_t>(weights.cols()), -1);
  for (Eigen::Index f = 0; f < weights.cols(); ++f)
    if (weights.col(f).maxCoeff() > 0.05) weights.col(f).maxCoeff(&top[static_cast<size_t>(f)]);
  const auto jaw = row.find("jawOpen");
  const double jaw_mean = jaw == row.end() ? 0.0 : weights.row(jaw->second).mean();
  for (const char* name : kForeign) {
    const auto it = row.find(name);
    if (it == row.end()) continue;
    const double share =
        static_cast<double>(std::count(top.begin(), top.end(), it->second)) / frames;
    const double mean = weights.row(it->second).mean();
    if (share < limits.foreign_share && !(jaw != row.end() && mean > jaw_mean && mean > 0.05))
      continue;
    out.push_back(
        {"foreign-shape", std::string(name) + " is the face's largest weight in " + Percent(share) +
                              " of frames (mean " + FormatFixed(mean, 2) + ", peak " +
                              FormatFixed(weights.row(it->second).maxCoeff(), 2) +
                              ", jawOpen mean " + FormatFixed(jaw_mean, 2) +
                              "): a shape speech does not use carries the markers; " + kCalibrate});
  }
  for (const auto& [name, r] : row) {
    const double share =
        static_cast<double>((weights.row(r).array() >= limits.pinned).count()) / frames;
    if (share <= limits.pinned_share) continue;
    out.push_back({"pinned", name + " at " + FormatFixed(limits.pinned, 2) + " or more in " +
                                 Percent(share) +
                                 " of frames: a target held at its end moves nothing; the face's "
                                 "rest pose or the marker-vertex map does not match the speaker"});
  }
  return out;
}

std::vector<QualityWarning> CheckJawFollowsLips(double r, const QualityLimits& limits) {
  if (!(r < limits.min_jaw_lips_r)) return {};  // NaN: no check
  return {{"jaw-lips", "jawOpen follows the lips' opening with r = " + FormatFixed(r, 2) +
                           " (below " + FormatFixed(limits.min_jaw_lips_r, 2) +
                           "): the mouth opens without the jaw; " + kCalibrate}};
}

std::vector<QualityWarning> CheckExpression(const std::string& expression,
                                            const std::vector<std::string>& names,
                                            const Eigen::MatrixXd& weights,
                                            const QualityLimits& limits) {
  static const std::map<std::string, std::vector<std::string>> signature = {
      {"happy", {"mouthSmileLeft", "mouthSmileRight"}},
      {"angry", {"browDownLeft", "browDownRight"}},
      {"sad", {"browInnerUp"}}};
  const auto it = signature.find(expression);
  if (it == signature.end() || weights.cols() == 0) return {};
  double sum = 0;
  int found = 0;
  for (const auto& s : it->second) {
    const auto at = std::find(names.begin(), names.end(), s);
    if (at == names.end() || at - names.begin() >= weights.rows()) continue;
    sum += weights.row(at - names.begin()).mean();
    ++found;
  }
  if (found == 0 || sum / found >= limits.min_signature) return {};
  std::string list;
  for (const auto& s : it->second) list += (list.empty() ? "" : ", ") + s;
  return {{"expression-signature", expression + " does not read: its signature shapes (" + list +
                                       ") average " + FormatFixed(sum / found, 2) + " (below " +
                                       FormatFixed(limits.min_signature, 2) + "); " + kCalibrate}};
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
  if (!fit.still_targets.empty()) {
    std::string list;
    for (const auto& t : fit.still_targets) list += (list.empty() ? "" : ", ") + t;
    out.push_back(
        {"still-targets", std::to_string(fit.still_targets.size()) +
                              " of the head's targets move no vertex (" + list +
                              "): left out of the solve, they animate nothing; the head was "
                              "exported without them"});
  }
  return out;
}

bool IsWholeFacePreset(const std::string& name) {
  auto ends = [&](const std::string& tail) {
    return name.size() >= tail.size() &&
           name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
  };
  return name.rfind("Fcl_ALL_", 0) == 0 || ends("_Hide") || ends("_Neutral") || name == "neutral";
}

}  // namespace facemo::synth
