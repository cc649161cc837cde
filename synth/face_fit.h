// Marker motion to a face's morph-target weights without an artist (beyond the paper):
// given the mesh vertex under each marker, the rest face is aligned to the markers' rest shape
// by a similarity (Umeyama 1991), the morph targets' displacements at those vertices become a
// basis in marker space, and every frame's marker displacement is fitted by bounded least
// squares, weights in [0, 1], with a small ridge (targets that move no marked vertex stay 0).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/face_model.h"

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

struct FitOptions {
  double ridge = 1e-5;  // relative to the mean squared column norm of the basis
};

struct FaceFit {
  std::vector<std::string> targets;    // the mesh's target names, one weight each
  std::vector<int> markers;            // indices of the used markers in the synthesis' list
  std::vector<std::string> unmatched;  // marked labels the synthesis does not have
  Eigen::MatrixXd basis_mm;            // (3 x used markers) x targets, displacement per unit weight
  Eigen::VectorXd rest_mm;             // the markers' rest shape, 3 x used markers
  double scale = 1.0;                  // face units per mm
  double alignment_rms_mm = 0.0;       // rest face vs rest markers after the similarity
  double ridge = 0.0;
};

// markers: labels of the synthesised markers; rest_mm: their rest shape (3 x markers, the shape
// the face's rest pose corresponds to, e.g. the silence key viseme). At least 4 markers must be
// matched. Throws facemo::Error naming the problem.
FaceFit PrepareFaceFit(const FaceMeshGeometry& mesh, const MarkerVertices& map,
                       const std::vector<std::string>& markers, const Eigen::VectorXd& rest_mm,
                       const FitOptions& options = {});

struct FitStats {
  double rms_residual_mm = 0.0;  // over every used marker coordinate and frame
  double mean_iterations = 0.0;
};

// Weights (targets x frames) in [0, 1] for marker trajectories (3 x markers) x frames.
Eigen::MatrixXd FitFaceWeights(const FaceFit& fit, const Eigen::MatrixXd& markers_mm,
                               FitStats* stats = nullptr);

}  // namespace facemo::synth
