// Non-negative and bounded least squares, the generic solvers learn and synth share (Eigen 3.4,
// Debian 12, has neither). Nnls: min ||A x - b|| subject to x >= 0, by Lawson and Hanson's
// active-set method ("Solving Least Squares Problems", 1974, ch. 23), for tiny problems (the
// paper's Eq. 2: a 5-D frame as a non-negative mix of 2 or 3 phoneme samples).
// BoundedLeastSquares: the box-constrained form the retargeting solve uses per frame.
#pragma once

#include <Eigen/Core>

namespace facemo {

// Returns x >= 0. Exact for full-rank A; with dependent columns, one minimiser.
Eigen::VectorXd Nnls(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, int max_iterations = 100);

// Bounded least squares in normal-equation form: min 1/2 x'Hx - g'x subject to lo <= x <= hi,
// H symmetric positive definite (A'A plus a ridge), by a primal active-set method (the
// bounded-variable generalisation of Lawson and Hanson's, as in Stark and Parker 1995): free
// variables are solved exactly, a step that would leave the box stops at the first bound, and
// the bound variable whose multiplier most violates optimality is freed. x0 (clamped) warm-starts
// it: consecutive frames of an animation differ little. iterations, if given, receives the count.
Eigen::VectorXd BoundedLeastSquares(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                    const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                    const Eigen::VectorXd& x0, int* iterations = nullptr);

}  // namespace facemo
