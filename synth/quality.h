// Quality warnings of a synthesis: the signs that a result which ran to the end is still not one
// an animator could use (a face barely tied to the markers, a lopsided or self-cancelling mouth,
// phones that had no shape, a learned model that was never used). facemo-synth prints each on
// stderr, lists them in report.md, and with --strict exits 1 after writing the output.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace facemo::synth {

// The limits, from what the demo's own syntheses reach (docs/synth.md, "Quality warnings"):
// the real head brunette-t aligns at rest to 4.97 mm RMS and fits at 0.22-0.54 mm RMS through
// its 36 marked vertices; the default face at 0.26 and 0.05-0.16 mm.
struct QualityLimits {
  int min_marked_vertices = 8;        // fewer cannot place both lips, the corners and the jaw
  double max_rest_alignment_mm = 10;  // twice the real head's rest alignment
  double max_fit_residual_mm = 1.5;   // three times the real head's largest fit residual
  double both_high = 0.5;  // antagonistic shapes (jawLeft/jawRight, ...) both at least this
  double lopsided = 0.5;   // a mirrored pair (mouthSmileLeft/Right, ...) apart by more than this
  // A shape speech and the four expressions do not use (jawForward, mouthDimple*, cheekPuff,
  // mouthShrug*, tongueOut, mouthLeft/Right) the largest weight of the face in this share of
  // frames, or on average above jawOpen: the markers are being explained by the wrong shape.
  double foreign_share = 0.2;
  double pinned = 0.95, pinned_share = 0.9;  // a target at `pinned` or more in nearly every frame
  double min_jaw_lips_r = 0.5;               // jawOpen against the lips' opening
  double min_signature = 0.2;                // the mean of an expression's signature shapes
};

struct QualityWarning {
  std::string code;     // "rest-alignment", "antagonistic", "lopsided", ...: stable, for scripts
  std::string message;  // one line, with the numbers and what to do
};

// What the face mapping reached (absent for the RBF mapping, which has no marked vertices).
struct FaceFitQuality {
  bool fitted = false;
  int marked_vertices = 0;
  double rest_alignment_mm = 0, fit_residual_mm = 0;
  std::vector<std::string> still_targets;  // targets that move no vertex (left out of the solve)
};

// jawOpen against the lips' opening (UL - LL) over the synthesis (NaN or no jawOpen: no check).
std::vector<QualityWarning> CheckJawFollowsLips(double r, const QualityLimits& limits = {});
// An expression's signature shapes (happy: mouthSmile*, angry: browDown*, sad: browInnerUp) on
// average below limits.min_signature, when the head has them.
std::vector<QualityWarning> CheckExpression(const std::string& expression,
                                            const std::vector<std::string>& names,
                                            const Eigen::MatrixXd& weights,
                                            const QualityLimits& limits = {});

// Weights: targets x frames, row b named names[b] (ARKit names are recognised for the pairs).
std::vector<QualityWarning> CheckWeights(const std::vector<std::string>& names,
                                         const Eigen::MatrixXd& weights, double rate_hz,
                                         const QualityLimits& limits = {});
std::vector<QualityWarning> CheckFaceFit(const FaceFitQuality& fit,
                                         const QualityLimits& limits = {});

// A VRM whole-face preset or hide shape (Fcl_ALL_*, *_Hide, *_Neutral, neutral): VRM runtimes
// drive it as the whole face, not as one shape of a mix, so the solve leaves it out unless asked.
bool IsWholeFacePreset(const std::string& name);

// The warnings as report.md lists them first ("" when there are none).
std::string WarningsMarkdown(const std::vector<QualityWarning>& warnings);
// With --strict, any warning fails the run after the output (`out`) was written.
void ThrowIfStrict(bool strict, const std::string& out,
                   const std::vector<QualityWarning>& warnings);

// Pearson's correlation of two equally long series; 0 when either is constant.
double Correlation(const Eigen::VectorXd& x, const Eigen::VectorXd& y);

// The antagonistic pairs and mirrored pairs among `names` (by ARKit-52 naming).
std::vector<std::pair<std::string, std::string>> AntagonisticPairs(
    const std::vector<std::string>& names);
std::vector<std::pair<std::string, std::string>> MirroredPairs(
    const std::vector<std::string>& names);

}  // namespace facemo::synth
