// EM-PCA (Roweis, "EM algorithms for PCA and SPCA", NIPS 1997), as the paper uses it for data too
// large for a full SVD: the principal subspace of k dimensions is found by alternating
//   E-step  X = (C^T C)^-1 C^T Y        (latent coordinates of the centred data Y, d x n)
//   M-step  C = Y X^T (X X^T)^-1        (the d x k basis)
// which costs O(d n k) per iteration and never forms the d x d covariance. At convergence C spans
// the leading k-dimensional subspace; an orthonormal basis of it, rotated by the eigenvectors of
// the k x k projected covariance, gives the components in order of variance.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace facemo::learn {

struct EmPcaOptions {
  int max_iterations = 500;
  double tolerance = 1e-10;  // relative change of the captured variance between iterations
  uint64_t seed = 1;         // the random initial basis
};

struct Pca {
  Eigen::VectorXd mean;         // d
  Eigen::MatrixXd components;   // d x k, orthonormal columns, by decreasing variance
  Eigen::VectorXd variances;    // k: variance along each component (divided by n - 1)
  double total_variance = 0.0;  // trace of the covariance (divided by n - 1)
  int iterations = 0;

  double explained() const { return total_variance > 0 ? variances.sum() / total_variance : 0; }
  Eigen::VectorXd Project(const Eigen::VectorXd& x) const {
    return components.transpose() * (x - mean);
  }
  Eigen::VectorXd Reconstruct(const Eigen::VectorXd& c) const { return mean + components * c; }
};

// data: one observation per column (d x n), n >= 2, k <= min(d, n - 1). Throws facemo::Error on
// non-finite values or impossible sizes.
Pca EmPca(const Eigen::MatrixXd& data, int k, const EmPcaOptions& options = {});

// The same subspace from Eigen's SVD of the centred data (the reference EmPca is checked against).
Pca SvdPca(const Eigen::MatrixXd& data, int k);

}  // namespace facemo::learn
