// A symmetric positive definite pentadiagonal system, factored as L D L^T (the trajectory model's
// generation, learn/trajectory.h, and the contacts' corrections, learn/contact.h).
#pragma once

#include <Eigen/Core>

namespace facemo::learn {

// A = L D L^T of a symmetric positive definite pentadiagonal A given by its diagonal a0 and its
// sub-diagonals a1 (a1(i) = A(i, i-1)) and a2 (a2(i) = A(i, i-2)), L unit lower triangular of
// bandwidth 2: O(n) to factor and to solve. (Eigen has banded storage but no banded factorisation.)
struct Pentadiagonal {
  Eigen::VectorXd dd, l1, l2;

  bool Factor(const Eigen::VectorXd& a0, const Eigen::VectorXd& a1, const Eigen::VectorXd& a2) {
    const Eigen::Index n = a0.size();
    dd.resize(n), l1 = Eigen::VectorXd::Zero(n), l2 = Eigen::VectorXd::Zero(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      if (i >= 2) l2(i) = a2(i) / dd(i - 2);
      if (i >= 1) l1(i) = (a1(i) - (i >= 2 ? l2(i) * dd(i - 2) * l1(i - 1) : 0.0)) / dd(i - 1);
      dd(i) = a0(i) - (i >= 1 ? l1(i) * l1(i) * dd(i - 1) : 0.0) -
              (i >= 2 ? l2(i) * l2(i) * dd(i - 2) : 0.0);
      if (!(dd(i) > 0)) return false;
    }
    return true;
  }
  // x = A^-1 b.
  void Solve(const Eigen::VectorXd& b, Eigen::VectorXd* x) const {
    const Eigen::Index n = dd.size();
    Eigen::VectorXd& y = *x;
    y.resize(n);
    for (Eigen::Index i = 0; i < n; ++i)
      y(i) = b(i) - (i >= 1 ? l1(i) * y(i - 1) : 0.0) - (i >= 2 ? l2(i) * y(i - 2) : 0.0);
    y.array() /= dd.array();
    for (Eigen::Index i = n - 1; i >= 0; --i)
      y(i) -= (i + 1 < n ? l1(i + 1) * y(i + 1) : 0.0) + (i + 2 < n ? l2(i + 2) * y(i + 2) : 0.0);
  }
  // The diagonal of A^-1 in O(n) (the recurrences of Takahashi et al. 1973 over the band: Z =
  // A^-1 satisfies Z = D^-1 L^-1 + (I - L^T) Z, whose entries within the band need only entries
  // within it further down).
  Eigen::VectorXd InverseDiagonal() const {
    const Eigen::Index n = dd.size();
    Eigen::VectorXd z0(n), z1 = Eigen::VectorXd::Zero(n), z2 = Eigen::VectorXd::Zero(n);
    // z0(i) = Z(i, i), z1(i) = Z(i + 1, i), z2(i) = Z(i + 2, i).
    for (Eigen::Index i = n - 1; i >= 0; --i) {
      const double a = i + 1 < n ? l1(i + 1) : 0.0, b = i + 2 < n ? l2(i + 2) : 0.0;
      const double zi1i1 = i + 1 < n ? z0(i + 1) : 0.0, zi2i2 = i + 2 < n ? z0(i + 2) : 0.0;
      const double zi2i1 = i + 1 < n ? z1(i + 1) : 0.0;
      if (i + 2 < n) z2(i) = -a * zi2i1 - b * zi2i2;
      if (i + 1 < n) z1(i) = -a * zi1i1 - b * zi2i1;
      z0(i) = 1 / dd(i) - a * z1(i) - b * z2(i);
    }
    return z0;
  }
};

}  // namespace facemo::learn
