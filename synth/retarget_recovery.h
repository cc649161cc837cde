// How well the retargeting solve (synth/face_fit.h) recovers weights that are known: a face (the
// performer) animated by a performance with ground truth, the vertices under its markers taken as
// markers (in mm, in a head frame turned and moved from the face's), Gaussian noise added, and
// solved onto a head: another identity's (the case production has), or the performer's own. Used by
// the recovery test (tests/synth/face_test.cc) and by facemo-bench-retarget, which chooses the
// priors' strengths with it on other performances than the test's.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/face_model.h"
#include "core/labels.h"
#include "core/markers.h"
#include "learn/rom.h"
#include "synth/face_fit.h"

namespace facemo::synth {

struct RecoveryResult {
  double weight_rmse = 0;     // over every target of the performance and frame
  double both_active = 0;     // the largest min(w_a, w_b) of an antagonistic pair in any frame
  double jaw_open_corr = 0;   // correlation of the solved jawOpen with the true one (0: none)
  double marker_rmse_mm = 0;  // the fit's residual at the markers
  // Shapes the performance never uses: the largest weight solved for one of them in any frame,
  // and the share of frames where one is above 0.1.
  double unused_max = 0, unused_above_share = 0;
  double seconds = 0;  // the solve's wall time
  int64_t frames = 0;
};

// A performance defined by its weights: names.size() x frames at rate_hz; names a face does not
// have stay 0 on it.
struct KnownPerformance {
  std::vector<std::string> names;
  Eigen::MatrixXd weights;
  double rate_hz = 120;
};

// The markers the performer's face makes for `weights` (3 x markers) x frames in mm, in a head
// frame turned and moved from the face's, with noise_mm of Gaussian noise per coordinate; `labels`
// receives the markers' labels (the map's), `rest_mm` their rest shape (no noise).
Eigen::MatrixXd PerformedMarkers(const FaceMeshGeometry& performer, const MarkerVertices& map,
                                 const KnownPerformance& truth, double noise_mm, uint64_t seed,
                                 std::vector<std::string>* labels, Eigen::VectorXd* rest_mm);

// A ROM take acted by a head with the pose table's shapes (learn/rom.h): each pose eased in over
// 0.25 s, held 0.6 s at 85-100 %, eased out, 0.3 s of rest between; `labels` receives poses.lab.
KnownPerformance ActedRom(const std::vector<learn::RomPose>& poses,
                          const std::vector<std::string>& names, double rate_hz, uint64_t seed,
                          std::vector<TimedLabel>* labels);

// Markers (3 x labels) x frames in mm as trajectories (a non-finite value: a gap).
MarkerTrajectories AsTrajectories(const std::vector<std::string>& labels,
                                  const Eigen::MatrixXd& markers_mm, double rate_hz);

// The solved weights (fit.targets x frames) against the truth.
RecoveryResult ScoreRecovery(const FaceFit& fit, const Eigen::MatrixXd& solved,
                             const KnownPerformance& truth);

// The performer's markers solved onto the head through its marked vertices.
RecoveryResult EvaluateRecovery(const FaceMeshGeometry& performer,
                                const MarkerVertices& performer_map, const FaceMeshGeometry& head,
                                const MarkerVertices& head_map, const KnownPerformance& truth,
                                double noise_mm, uint64_t seed, const FitOptions& options);
// The same with one face as performer and head.
RecoveryResult EvaluateRecovery(const FaceMeshGeometry& face, const MarkerVertices& map,
                                const std::vector<std::string>& names, const Eigen::MatrixXd& truth,
                                double rate_hz, double noise_mm, uint64_t seed,
                                const FitOptions& options);

}  // namespace facemo::synth
