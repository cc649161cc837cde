#include "learn/em_pca.h"

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>

#include "core/error.h"

namespace facemo::learn {
namespace {

void CheckInput(const Eigen::MatrixXd& data, int k) {
  if (data.cols() < 2)
    throw Error("PCA: expected at least 2 observations, found " + std::to_string(data.cols()));
  if (k < 1 || k > data.rows() || k > data.cols() - 1) {
    throw Error("PCA: cannot keep " + std::to_string(k) + " dimensions of " +
                std::to_string(data.rows()) + "-D data with " + std::to_string(data.cols()) +
                " observations");
  }
  if (!data.allFinite()) throw Error("PCA: the data hold NaN or infinite values");
}

// Orders an orthonormal basis Q (d x k) of the subspace by variance: eigenvectors of the projected
// covariance.
void Finish(const Eigen::MatrixXd& centred, const Eigen::MatrixXd& q, Pca& pca) {
  const double n1 = static_cast<double>(centred.cols() - 1);
  const Eigen::MatrixXd z = q.transpose() * centred;  // k x n
  const Eigen::MatrixXd cov = z * z.transpose() / n1;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  const int k = static_cast<int>(q.cols());
  pca.components.resize(q.rows(), k);
  pca.variances.resize(k);
  for (int i = 0; i < k; ++i) {
    const int j = k - 1 - i;  // ascending -> descending
    Eigen::VectorXd c = q * eig.eigenvectors().col(j);
    // A sign convention so that runs and methods agree: the largest entry is positive.
    Eigen::Index big = 0;
    c.cwiseAbs().maxCoeff(&big);
    if (c(big) < 0) c = -c;
    pca.components.col(i) = c;
    pca.variances(i) = std::max(0.0, eig.eigenvalues()(j));
  }
  pca.total_variance = centred.squaredNorm() / n1;
}

}  // namespace

Pca EmPca(const Eigen::MatrixXd& data, int k, const EmPcaOptions& options) {
  CheckInput(data, k);
  Pca pca;
  pca.mean = data.rowwise().mean();
  const Eigen::MatrixXd y = data.colwise() - pca.mean;
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd c(y.rows(), k);
  for (Eigen::Index i = 0; i < c.size(); ++i) c.data()[i] = normal(rng);
  double previous = -1;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    // E-step and M-step; the basis is re-orthonormalized each time (same subspace, better
    // conditioned normal equations).
    c = c.householderQr().householderQ() * Eigen::MatrixXd::Identity(y.rows(), k);
    const Eigen::MatrixXd x = c.transpose() * y;  // C orthonormal: (C^T C)^-1 = I
    const Eigen::MatrixXd xxt = x * x.transpose();
    c = (y * x.transpose()) * xxt.ldlt().solve(Eigen::MatrixXd::Identity(k, k));
    const Eigen::MatrixXd q =
        c.householderQr().householderQ() * Eigen::MatrixXd::Identity(y.rows(), k);
    const double captured = (q.transpose() * y).squaredNorm();
    if (previous >= 0 && std::abs(captured - previous) <= options.tolerance * captured) {
      c = q;
      ++it;
      break;
    }
    previous = captured;
  }
  const Eigen::MatrixXd q =
      c.householderQr().householderQ() * Eigen::MatrixXd::Identity(y.rows(), k);
  Finish(y, q, pca);
  pca.iterations = it;
  return pca;
}

Pca SvdPca(const Eigen::MatrixXd& data, int k) {
  CheckInput(data, k);
  Pca pca;
  pca.mean = data.rowwise().mean();
  const Eigen::MatrixXd y = data.colwise() - pca.mean;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(y, Eigen::ComputeThinU);
  Finish(y, svd.matrixU().leftCols(k), pca);
  return pca;
}

}  // namespace facemo::learn
