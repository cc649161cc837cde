// Non-negative least squares, min ||A x - b|| subject to x >= 0, by Lawson and Hanson's active-set
// method ("Solving Least Squares Problems", 1974, ch. 23). Eigen 3.4 (Debian 12) has no NNLS; the
// problems here are tiny (a 5-D frame as a non-negative mix of 2 or 3 phoneme samples).
#pragma once

#include <Eigen/Core>

namespace facemo::learn {

// Returns x >= 0. Exact for full-rank A; with dependent columns, one minimiser.
Eigen::VectorXd Nnls(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, int max_iterations = 100);

}  // namespace facemo::learn
