// The generic least-squares solvers of core/nnls.h against exhaustive search and the
// optimality conditions.
#include "core/nnls.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

namespace facemo {
namespace {

TEST(Nnls, MatchesTheBestOfEveryActiveSet) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 2 + trial % 2;
    Eigen::MatrixXd a(5, n);
    Eigen::VectorXd b(5);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = g(rng);
    for (int i = 0; i < 5; ++i) b(i) = g(rng);
    const Eigen::VectorXd x = Nnls(a, b);
    EXPECT_GE(x.minCoeff(), 0.0);
    // Exhaustive: least squares on every subset, keep the feasible ones.
    double best = b.squaredNorm();
    for (int mask = 1; mask < (1 << n); ++mask) {
      std::vector<int> idx;
      for (int j = 0; j < n; ++j) {
        if (mask & (1 << j)) idx.push_back(j);
      }
      Eigen::MatrixXd s(5, static_cast<Eigen::Index>(idx.size()));
      for (size_t k = 0; k < idx.size(); ++k) s.col(static_cast<Eigen::Index>(k)) = a.col(idx[k]);
      const Eigen::VectorXd z = s.colPivHouseholderQr().solve(b);
      if (z.minCoeff() < 0) continue;
      best = std::min(best, (s * z - b).squaredNorm());
    }
    EXPECT_NEAR((a * x - b).squaredNorm(), best, 1e-9 * (1 + best)) << trial;
  }
}

// Bounded least squares: the answer satisfies the optimality conditions of the box-constrained
// problem (free variables have zero gradient, bound ones a gradient pointing outwards), for
// well- and ill-conditioned problems, from any warm start.
TEST(BoundedLeastSquares, SatisfiesTheKktConditions) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 2 + trial % 12, m = n + 3 - (trial % 3) * 2;
    Eigen::MatrixXd a(m, n);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = g(rng);
    if (trial % 5 == 0) a.col(n - 1) = a.col(0) * 1.0001;  // nearly collinear
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(m, [&] { return 2 * g(rng); });
    Eigen::MatrixXd h = a.transpose() * a;
    h.diagonal().array() += 1e-6;
    const Eigen::VectorXd gv = a.transpose() * b;
    const Eigen::VectorXd lo = Eigen::VectorXd::Zero(n), hi = Eigen::VectorXd::Ones(n);
    const Eigen::VectorXd x0 = Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); });
    int it = 0;
    const Eigen::VectorXd x =
        BoundedLeastSquares(h, gv, lo, hi, trial % 2 ? x0 : Eigen::VectorXd(), &it);
    ASSERT_GE(x.minCoeff(), 0.0);
    ASSERT_LE(x.maxCoeff(), 1.0);
    const Eigen::VectorXd grad = h * x - gv;
    const double tol = 1e-7 * (1 + gv.norm());
    for (int j = 0; j < n; ++j) {
      if (x(j) > 1e-12 && x(j) < 1 - 1e-12) {
        EXPECT_NEAR(grad(j), 0.0, tol) << trial;
      } else if (x(j) <= 1e-12) {
        EXPECT_GE(grad(j), -tol) << trial;
      } else {
        EXPECT_LE(grad(j), tol) << trial;
      }
    }
    EXPECT_LT(it, 20 * n + 20) << trial;
  }
}

}  // namespace
}  // namespace facemo
