#include "core/nnls.h"

#include <Eigen/Dense>
#include <limits>
#include <vector>

namespace facemo {

Eigen::VectorXd Nnls(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, int max_iterations) {
  const Eigen::Index n = a.cols();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<bool> passive(n, false);
  const double tol = 1e-12 * std::max(1.0, a.norm() * b.norm());
  // Least squares over the passive set, zeros elsewhere.
  auto solve_passive = [&]() {
    std::vector<Eigen::Index> idx;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (passive[j]) idx.push_back(j);
    }
    Eigen::MatrixXd ap(a.rows(), static_cast<Eigen::Index>(idx.size()));
    for (size_t k = 0; k < idx.size(); ++k) ap.col(static_cast<Eigen::Index>(k)) = a.col(idx[k]);
    const Eigen::VectorXd zp = ap.colPivHouseholderQr().solve(b);
    Eigen::VectorXd z = Eigen::VectorXd::Zero(n);
    for (size_t k = 0; k < idx.size(); ++k) z(idx[k]) = zp(static_cast<Eigen::Index>(k));
    return z;
  };
  for (int outer = 0; outer < max_iterations; ++outer) {
    const Eigen::VectorXd w = a.transpose() * (b - a * x);  // the negative gradient
    Eigen::Index best = -1;
    double best_w = tol;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!passive[j] && w(j) > best_w) best_w = w(j), best = j;
    }
    if (best < 0) break;  // Kuhn-Tucker conditions hold
    passive[best] = true;
    for (int inner = 0; inner < max_iterations; ++inner) {
      const Eigen::VectorXd z = solve_passive();
      bool feasible = true;
      for (Eigen::Index j = 0; j < n; ++j) feasible &= !passive[j] || z(j) > 0;
      if (feasible) {
        x = z;
        break;
      }
      // Step from x towards z as far as feasibility allows; variables that hit zero leave.
      double alpha = std::numeric_limits<double>::infinity();
      for (Eigen::Index j = 0; j < n; ++j) {
        if (passive[j] && z(j) <= 0) alpha = std::min(alpha, x(j) / (x(j) - z(j)));
      }
      x += alpha * (z - x);
      for (Eigen::Index j = 0; j < n; ++j) {
        if (passive[j] && x(j) <= 1e-15) passive[j] = false, x(j) = 0;
      }
    }
  }
  return x;
}

Eigen::VectorXd BoundedLeastSquares(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                    const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                    const Eigen::VectorXd& x0, int* iterations) {
  const Eigen::Index n = g.size();
  // State of each variable: 0 free, -1 at lo, +1 at hi.
  std::vector<int> state(static_cast<size_t>(n), 0);
  Eigen::VectorXd x = lo.cwiseMax(0.0).cwiseMin(hi);
  if (x0.size() == n) x = x0.cwiseMax(lo).cwiseMin(hi);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (x(j) <= lo(j))
      state[static_cast<size_t>(j)] = -1;
    else if (x(j) >= hi(j))
      state[static_cast<size_t>(j)] = 1;
  }
  const double tol = 1e-12 * std::max(1.0, h.diagonal().cwiseAbs().maxCoeff());
  int it = 0;
  const int max_it = 20 * static_cast<int>(n) + 20;
  for (; it < max_it; ++it) {
    // Solve for the free variables with the bound ones fixed.
    std::vector<Eigen::Index> f;
    for (Eigen::Index j = 0; j < n; ++j)
      if (state[static_cast<size_t>(j)] == 0) f.push_back(j);
    Eigen::VectorXd z = x;
    if (!f.empty()) {
      const auto nf = static_cast<Eigen::Index>(f.size());
      Eigen::MatrixXd hff(nf, nf);
      Eigen::VectorXd rhs(nf);
      for (Eigen::Index a = 0; a < nf; ++a) {
        rhs(a) = g(f[static_cast<size_t>(a)]);
        for (Eigen::Index j = 0; j < n; ++j)
          if (state[static_cast<size_t>(j)] != 0) rhs(a) -= h(f[static_cast<size_t>(a)], j) * x(j);
        for (Eigen::Index b = 0; b < nf; ++b)
          hff(a, b) = h(f[static_cast<size_t>(a)], f[static_cast<size_t>(b)]);
      }
      const Eigen::VectorXd zf = hff.ldlt().solve(rhs);
      for (Eigen::Index a = 0; a < nf; ++a) z(f[static_cast<size_t>(a)]) = zf(a);
    }
    // Step towards z; stop at the first bound on the way.
    double alpha = 1.0;
    Eigen::Index blocking = -1;
    for (Eigen::Index j : f) {
      const double d = z(j) - x(j);
      if (z(j) < lo(j) && d < 0) {
        const double a = (lo(j) - x(j)) / d;
        if (a < alpha) alpha = a, blocking = j;
      } else if (z(j) > hi(j) && d > 0) {
        const double a = (hi(j) - x(j)) / d;
        if (a < alpha) alpha = a, blocking = j;
      }
    }
    x += alpha * (z - x);
    if (blocking >= 0) {
      state[static_cast<size_t>(blocking)] = z(blocking) < lo(blocking) ? -1 : 1;
      x(blocking) = state[static_cast<size_t>(blocking)] < 0 ? lo(blocking) : hi(blocking);
      continue;
    }
    // At the minimum over the free set: free the bound variable whose multiplier is wrong.
    const Eigen::VectorXd grad = h * x - g;
    Eigen::Index worst = -1;
    double worst_v = tol;
    for (Eigen::Index j = 0; j < n; ++j) {
      const int s = state[static_cast<size_t>(j)];
      const double v = s < 0 ? -grad(j) : s > 0 ? grad(j) : 0.0;  // > 0: moving inwards helps
      if (v > worst_v) worst_v = v, worst = j;
    }
    if (worst < 0) break;
    state[static_cast<size_t>(worst)] = 0;
  }
  if (iterations) *iterations = it;
  return x.cwiseMax(lo).cwiseMin(hi);
}

}  // namespace facemo
