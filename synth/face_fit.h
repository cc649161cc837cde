// Marker motion to a face's morph-target weights without an artist (beyond the paper):
// given the mesh vertex under each marker, the rest face is aligned to the markers' rest shape
// by a similarity (Umeyama 1991), the morph targets' displacements at those vertices become a
// basis B in marker space, and the weights W (targets x frames, in [0, 1]) solve
//
//   min  sum_f |B w_f - d_f|^2                      the markers (mm^2)
//      + sparsity   sum_f 1'w_f                     few shapes at once (an L1 norm: w >= 0)
//      + smoothness (rate/120)^2 sum_f |w_f - w_f-1|^2   no flicker (the same at any rate)
//      + symmetry   sum_f sum_(l,r) (w_l - w_r)^2   mirrored pairs alike unless the markers differ
//      + a small ridge,
//   subject to 0 <= w <= 1 and, for antagonistic pairs (jawLeft/jawRight, mouthPucker/
//   mouthStretch*, ...; synth/quality.h), never both above 0 in a frame:
// the spacetime retargeting of Seol et al. 2012 with the priors of Lewis and Anjyo 2010 and
// Ribera et al. 2017. The convex part is solved by ADMM over the whole take (FitOptions::solver;
// face_fit.cc, SpacetimeAdmm), or by block Gauss-Seidel over the frames (the solve before it,
// the bench's baseline); exclusivity by deactivation: where the convex solution has both shapes
// of a pair, the weaker is held at 0 in that frame and the rest solved again. Strengths are in
// mm^2 of marker residual per unit of the penalty, chosen by measurement (facemo-bench-retarget;
// docs/synth.md, "Retargeting solve"). `priors = false` is the plain per-frame bounded least
// squares, the baseline it is measured against.
//
// The head's targets are brought into the speaker's space at each marker by one of two transfers
// (FitOptions::transfer): a similarity of the whole face (the default: the rest shapes aligned by
// Umeyama's method; a displacement keeps its direction and is scaled by the one ratio of face
// sizes), or the warp: a smooth map from the speaker's rest markers onto the head's marked
// vertices (a regularised polyharmonic spline with its linear part), whose Jacobian at each marker
// carries the displacements between the two identities' local proportions and orientations
// (expression cloning, Noh and Neumann 2001; the local frame of deformation transfer, Sumner and
// Popovic 2004). Measured (facemo-bench-retarget; docs/synth.md, "Across identities"): between the
// two real heads the warp recovers known weights worse than the similarity at every smoothing
// (RMSE 0.016-0.047 against 0.012-0.015), and from the performer it changes nothing that matters
// (happy's smile 0.06 against 0.05): what differs between a speaker and a head is what each shape
// does, not where the markers sit. The speaker's ROM calibration (PrepareCalibratedFit) is what
// carries the motion across identities.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/face_model.h"
#include "learn/rom.h"

namespace facemo::synth {

// docs/formats/marker-vertices.md: which vertex of which mesh lies under each marker.
struct MarkerVertices {
  std::string mesh;
  std::map<std::string, int> vertices;  // marker label -> vertex index in the mesh
  std::vector<std::string> targets;     // the targets to fit; empty: every target of the mesh
};
MarkerVertices ReadMarkerVertices(const std::filesystem::path& path);
// The same from JSON already parsed; `source` names the file in messages.
MarkerVertices MarkerVerticesFromJson(const nlohmann::json& j, const std::string& source);

enum class SpacetimeSolver { kAdmm, kGaussSeidel };

// How the head's displacements are carried into the speaker's proportions (see above).
enum class RestTransfer { kSimilarity, kWarp };

struct FitOptions {
  RestTransfer transfer = RestTransfer::kSimilarity;
  // The warp's smoothing: 0 interpolates the rest markers exactly, large values tend to the best
  // affine map; in units of the spline's kernel over the face's RMS radius (dimensionless).
  // Chosen by facemo-bench-retarget on another head pair than the tests'.
  double warp_smoothing = 1.0;
  double ridge = 1e-5;  // relative to the mean squared column norm of the basis
  bool priors = true;   // false: per-frame bounded least squares only
  // Chosen by facemo-bench-retarget (docs/synth.md, "Retargeting solve").
  double sparsity = 0.5;     // mm^2 per unit weight
  double smoothness = 80.0;  // mm^2 per unit^2 of change between frames at 120 Hz
  double symmetry = 20.0;    // mm^2 per unit^2 of left-right difference
  bool exclusive = true;     // antagonistic pairs never both active in a frame
  // How the spacetime problem is solved: ADMM over the whole take (default; synth/face_fit.cc,
  // SpacetimeAdmm), or block Gauss-Seidel over the frames (the solve before it, kept as the
  // bench's baseline).
  SpacetimeSolver solver = SpacetimeSolver::kAdmm;
  // ADMM's steps in AVX2 and FMA where the processor has them (false: the portable steps, which
  // the tests compare with them).
  bool vectorized = true;
  int max_iterations = 2000;  // ADMM iterations
  int max_sweeps = 200;       // Gauss-Seidel sweeps over the frames
  double tolerance = 1e-3;    // stop when no weight moves more than this (and, for ADMM, the
                              // weights meet their bounds to it)
};

// A head target that names a mix of ARKit shapes rather than one: the VRM presets (aa ih ou ee oh,
// happy angry sad relaxed surprised, blink blinkLeft blinkRight; VRM 0.x's names are read as
// VRM 1.0's) and Oculus visemes (viseme_PP ... viseme_U). With a ROM calibration its column is the
// same mix of the speaker's columns (PrepareCalibratedFit), on a head that has none of the mix's
// ARKit shapes itself (where it has them, those are solved instead). The mixes are the shapes'
// usual reading (VRM's and Oculus's own descriptions of them), not measured on a head.
struct ShapeRecipe {
  std::string name;
  std::vector<std::pair<std::string, double>> arkit;  // ARKit shape -> weight at the preset's 1
};
const std::vector<ShapeRecipe>& PresetRecipes();

struct FaceFit {
  std::vector<std::string> targets;    // the mesh's target names, one weight each
  std::vector<std::string> composite;  // of them, those solved through a PresetRecipes() mix
  std::vector<int> markers;            // indices of the used markers in the synthesis' list
  std::vector<std::string> unmatched;  // marked labels the motion lacks or has no rest for
  Eigen::MatrixXd basis_mm;            // (3 x used markers) x targets, displacement per unit weight
  Eigen::VectorXd rest_mm;             // the markers' rest shape, 3 x used markers
  double scale = 1.0;                  // face units per mm
  double alignment_rms_mm = 0.0;       // rest face vs rest markers after the similarity
  double ridge = 0.0;
  FitOptions options;
  std::vector<std::pair<int, int>> antagonists, mirrored;  // pairs of columns of basis_mm
};

// markers: labels of the synthesised markers; rest_mm: their rest shape (3 x markers, the shape
// the face's rest pose corresponds to, e.g. the silence key viseme). At least 4 markers must be
// matched. Throws facemo::Error naming the problem.
FaceFit PrepareFaceFit(const FaceMeshGeometry& mesh, const MarkerVertices& map,
                       const std::vector<std::string>& markers, const Eigen::VectorXd& rest_mm,
                       const FitOptions& options = {});

// The same solve with the speaker's own ROM calibration as the basis (learn/rom.h): the columns
// are the speaker's marker displacements for a unit weight of each shape, so the weights mean
// what the shapes' names mean whatever the head's proportions; the head only names the shapes it
// has (`head_targets`, e.g. FaceMeshGeometry::target_names). The fit's targets are the calibrated
// shapes the head has, in the head's order; the rest of the head's targets stay at 0. Throws
// facemo::Error when fewer than 4 of the calibration's markers are synthesised or the head has
// none of its shapes.
FaceFit PrepareCalibratedFit(const learn::Calibration& calibration,
                             const std::vector<std::string>& head_targets,
                             const std::vector<std::string>& markers,
                             const FitOptions& options = {});

// Lip contact inside the solve (synth/lip_seal.h): at `frames` the rows' values C w (mm, the
// head's upper minus lower lip at its lip pairs, per unit weight of the fit's targets) are pulled
// to `target_mm` with `strength`, in mm^2 of marker residual per mm^2 of lip gap: a strongly
// weighted target where the lips must meet, solved with the rest (ADMM's z-step is then that
// frame's bounded least squares with it; the per-frame and Gauss-Seidel solves add it to their
// frame's system), not an edit after the solve.
struct FitContacts {
  Eigen::MatrixXd rows_mm;           // k x the fit's targets
  Eigen::VectorXd target_mm;         // k
  std::vector<Eigen::Index> frames;  // increasing
  double strength = 50.0;
};

struct FitStats {
  double rms_residual_mm = 0.0;  // over every used marker coordinate and frame
  double mean_iterations = 0.0;  // active-set iterations per frame (the last pass)
  int sweeps = 0;                // Gauss-Seidel sweeps (both passes)
  int deactivated = 0;           // (frame, shape) held at 0 for exclusivity
};

// Weights (targets x frames) in [0, 1] for marker trajectories (3 x markers) x frames at
// rate_hz (the smoothness is per 1/120 s). A frame with a non-finite marker is a gap: the
// priors carry the weights across it.
// `contacts` (optional) holds the lips together where they must meet.
Eigen::MatrixXd FitFaceWeights(const FaceFit& fit, const Eigen::MatrixXd& markers_mm,
                               double rate_hz = 120.0, FitStats* stats = nullptr,
                               const FitContacts* contacts = nullptr);

}  // namespace facemo::synth
