// How well the retargeting solve (synth/face_fit.h) recovers weights that are known: a face
// animated by a performance with ground truth, the vertices under the markers taken as markers
// (in mm, in a head frame turned and moved from the face's), Gaussian noise added, solved. Used by
// the recovery test (tests/synth/face_test.cc) and by facemo-bench-retarget, which chooses the
// priors' strengths with it on other performances than the test's.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/face_model.h"
#include "synth/face_fit.h"

namespace facemo::synth {

struct RecoveryResult {
  double weight_rmse = 0;     // over every target of the performance and frame
  double both_active = 0;     // the largest min(w_a, w_b) of an antagonistic pair in any frame
  double jaw_open_corr = 0;   // correlation of the solved jawOpen with the true one (0: none)
  double marker_rmse_mm = 0;  // the fit's residual at the markers
  double seconds = 0;         // the solve's wall time
  int64_t frames = 0;
};

// truth: names.size() x frames weights at rate_hz; names the face does not have stay 0.
RecoveryResult EvaluateRecovery(const FaceMeshGeometry& face, const MarkerVertices& map,
                                const std::vector<std::string>& names, const Eigen::MatrixXd& truth,
                                double rate_hz, double noise_mm, uint64_t seed,
                                const FitOptions& options);

}  // namespace facemo::synth
