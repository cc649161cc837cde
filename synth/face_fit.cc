#include "synth/face_fit.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "core/error.h"
#include "core/json_io.h"
#include "core/nnls.h"
#include "synth/quality.h"

namespace facemo::synth {

MarkerVertices ReadMarkerVertices(const std::filesystem::path& path) {
  return MarkerVerticesFromJson(ReadJsonFile(path), path.string());
}

MarkerVertices MarkerVerticesFromJson(const nlohmann::json& j, const std::string& source) {
  const std::filesystem::path path = source;
  return WithJsonErrors(path, [&] {
    const JsonFields f(j, path.string());
    if (f.String("format") != "facemo-marker-vertices")
      f.Fail("format", "\"facemo-marker-vertices\"");
    f.CheckVersion("facemo-marker-vertices", 1);
    MarkerVertices m;
    m.mesh = f.String("mesh");
    const JsonFields v = f.Object("vertices");
    for (const auto& [label, index] : v.json().items()) {
      const int64_t i = v.Integer(label);
      if (i < 0 || i > 100000000) v.Fail(label, "a vertex index >= 0");
      m.vertices[label] = static_cast<int>(i);
    }
    if (m.vertices.empty()) f.Fail("vertices", "at least one marker");
    if (f.Has("targets")) {
      for (const auto& t : f.Array("targets")) {
        if (!t.is_string()) f.Fail("targets", "an array of target names");
        m.targets.push_back(t.get<std::string>());
      }
    }
    return m;
  });
}

namespace {

void FinishFit(FaceFit& fit, const FitOptions& options);

// The warp's Jacobian at each source point (3 x n, mm) onto dst (3 x n, head units): y = a0 +
// A' u + sum_i w_i |u - u_i|^3, u = (x - mean) / radius, with (K + smoothing I) w + P a = y at
// the points and P' w = 0 (the polyharmonic spline of order 2 in 3-D, which its linear part
// makes well posed). Returned in head units per mm.
std::vector<Eigen::Matrix3d> WarpJacobians(const Eigen::MatrixXd& src, const Eigen::MatrixXd& dst,
                                           double smoothing) {
  const Eigen::Index n = src.cols();
  const Eigen::Vector3d mean = src.rowwise().mean();
  const double radius =
      std::max(1e-9, std::sqrt((src.colwise() - mean).squaredNorm() / static_cast<double>(n)));
  const Eigen::MatrixXd u = (src.colwise() - mean) / radius;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n + 4, n + 4);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) a(i, j) = std::pow((u.col(i) - u.col(j)).norm(), 3);
  a.topLeftCorner(n, n).diagonal().array() += smoothing;
  a.block(0, n, n, 1).setOnes();
  a.block(0, n + 1, n, 3) = u.transpose();
  a.block(n, 0, 4, n) = a.block(0, n, n, 4).transpose();
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n + 4, 3);
  b.topRows(n) = dst.transpose();
  const Eigen::MatrixXd x = a.fullPivLu().solve(b);
  std::vector<Eigen::Matrix3d> out(static_cast<size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Matrix3d j = x.block(n + 1, 0, 3, 3).transpose();  // d y / d u
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d r = u.col(k) - u.col(i);
      j += x.row(i).transpose() * (3.0 * r.norm() * r).transpose();
    }
    out[static_cast<size_t>(k)] = j / radius;
  }
  return out;
}

}  // namespace

FaceFit PrepareFaceFit(const FaceMeshGeometry& mesh, const MarkerVertices& map,
                       const std::vector<std::string>& markers, const Eigen::VectorXd& rest_mm,
                       const FitOptions& options) {
  if (rest_mm.size() != 3 * static_cast<Eigen::Index>(markers.size()))
    throw Error("PrepareFaceFit: the rest shape must have 3 values per marker");
  FaceFit fit;
  std::vector<int> vertex;
  for (const auto& [label, v] : map.vertices) {
    const auto it = std::find(markers.begin(), markers.end(), label);
    // A marker the motion lacks, or whose rest position is unknown (no sample at rest).
    if (it == markers.end() || !rest_mm.segment<3>(3 * (it - markers.begin())).allFinite()) {
      fit.unmatched.push_back(label);
      continue;
    }
    if (v >= mesh.rest.rows())
      throw Error("marker " + label + ": vertex " + std::to_string(v) + " is not in mesh " +
                  mesh.name + " (" + std::to_string(mesh.rest.rows()) + " vertices)");
    fit.markers.push_back(static_cast<int>(it - markers.begin()));
    vertex.push_back(v);
  }
  const auto n = static_cast<Eigen::Index>(fit.markers.size());
  if (n < 4)
    throw Error("mesh " + mesh.name + ": only " + std::to_string(n) +
                " of its marked vertices carry a marker of the synthesis (4 are needed)");
  // face = s R marker + t, from the rest shapes.
  Eigen::MatrixXd src(3, n), dst(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    src.col(k) = rest_mm.segment<3>(3 * fit.markers[static_cast<size_t>(k)]);
    dst.col(k) = mesh.rest.row(vertex[static_cast<size_t>(k)]).transpose().cast<double>();
  }
  const Eigen::Matrix4d sim = Eigen::umeyama(src, dst, true);
  const Eigen::Matrix3d sr = sim.block<3, 3>(0, 0);
  fit.scale = std::cbrt(sr.determinant());
  const Eigen::Matrix3d r = sr / fit.scale;
  const Eigen::MatrixXd mapped = (sr * src).colwise() + sim.block<3, 1>(0, 3);
  fit.alignment_rms_mm = std::sqrt((mapped - dst).squaredNorm() / n) / fit.scale;
  fit.rest_mm.resize(3 * n);
  for (Eigen::Index k = 0; k < n; ++k) fit.rest_mm.segment<3>(3 * k) = src.col(k);
  // How a head displacement at marker k becomes a speaker displacement: the inverse of the
  // similarity's linear part, or of the warp's Jacobian there.
  std::vector<Eigen::Matrix3d> to_speaker(static_cast<size_t>(n), r.transpose() / fit.scale);
  if (options.transfer == RestTransfer::kWarp && n >= 5) {
    const std::vector<Eigen::Matrix3d> j = WarpJacobians(src, dst, options.warp_smoothing);
    for (Eigen::Index k = 0; k < n; ++k) {
      const Eigen::Matrix3d& jk = j[static_cast<size_t>(k)];
      // A Jacobian that folds or flips the face there (a landmark wildly off) keeps the similarity.
      if (jk.determinant() > 0.05 * sr.determinant())
        to_speaker[static_cast<size_t>(k)] = jk.inverse();
    }
  }
  // Each target's displacement at the marked vertices, brought into marker space.
  std::vector<size_t> used;
  if (map.targets.empty()) {
    for (size_t t = 0; t < mesh.own_targets; ++t) used.push_back(t);
  } else {
    for (const auto& name : map.targets) {
      const auto it = std::find(mesh.target_names.begin(), mesh.target_names.end(), name);
      if (it == mesh.target_names.end())
        throw Error("marker vertices: target " + name + " is not a morph target of mesh " +
                    mesh.name);
      used.push_back(static_cast<size_t>(it - mesh.target_names.begin()));
    }
  }
  fit.basis_mm.resize(3 * n, static_cast<Eigen::Index>(used.size()));
  for (size_t c = 0; c < used.size(); ++c) {
    const size_t t = used[c];
    fit.targets.push_back(mesh.target_names[t]);
    for (Eigen::Index k = 0; k < n; ++k) {
      const Eigen::Vector3d d =
          mesh.deltas[t].row(vertex[static_cast<size_t>(k)]).transpose().cast<double>();
      fit.basis_mm.block<3, 1>(3 * k, static_cast<Eigen::Index>(c)) =
          to_speaker[static_cast<size_t>(k)] * d;
    }
  }
  FinishFit(fit, options);
  return fit;
}

namespace {

// The ridge, the options and the pairs of a fit whose basis and targets are set.
void FinishFit(FaceFit& fit, const FitOptions& options) {
  const double mean_sq = fit.basis_mm.colwise().squaredNorm().mean();
  fit.ridge = options.ridge * std::max(mean_sq, 1e-12);
  fit.options = options;
  auto column = [&](const std::string& name) {
    return static_cast<int>(std::find(fit.targets.begin(), fit.targets.end(), name) -
                            fit.targets.begin());
  };
  for (const auto& [a, b] : AntagonisticPairs(fit.targets))
    fit.antagonists.emplace_back(column(a), column(b));
  for (const auto& [left, right] : MirroredPairs(fit.targets))
    fit.mirrored.emplace_back(column(left), column(right));
}

}  // namespace

FaceFit PrepareCalibratedFit(const learn::Calibration& c,
                             const std::vector<std::string>& head_targets,
                             const std::vector<std::string>& markers, const FitOptions& options) {
  FaceFit fit;
  std::vector<Eigen::Index> rows;  // the calibration's marker index of each used marker
  for (size_t k = 0; k < c.markers.size(); ++k) {
    const auto it = std::find(markers.begin(), markers.end(), c.markers[k]);
    if (it == markers.end()) {
      fit.unmatched.push_back(c.markers[k]);
      continue;
    }
    fit.markers.push_back(static_cast<int>(it - markers.begin()));
    rows.push_back(static_cast<Eigen::Index>(k));
  }
  const auto n = static_cast<Eigen::Index>(rows.size());
  if (n < 4)
    throw Error("the calibration's markers: only " + std::to_string(n) + " of its " +
                std::to_string(c.markers.size()) +
                " markers are in the motion (4 are needed; the calibration is of another rig?)");
  std::vector<Eigen::Index> cols;
  for (const auto& t : head_targets) {
    const auto it = std::find(c.shapes.begin(), c.shapes.end(), t);
    if (it == c.shapes.end() ||
        std::find(fit.targets.begin(), fit.targets.end(), t) != fit.targets.end())
      continue;
    fit.targets.push_back(t);
    cols.push_back(it - c.shapes.begin());
  }
  if (cols.empty())
    throw Error("the head has none of the calibration's " + std::to_string(c.shapes.size()) +
                " shapes (" + (c.shapes.empty() ? std::string() : c.shapes.front()) +
                ", ...): it needs ARKit-named targets");
  fit.rest_mm.resize(3 * n);
  fit.basis_mm.resize(3 * n, static_cast<Eigen::Index>(cols.size()));
  for (Eigen::Index k = 0; k < n; ++k) {
    fit.rest_mm.segment<3>(3 * k) = c.rest_mm.segment<3>(3 * rows[static_cast<size_t>(k)]);
    for (size_t j = 0; j < cols.size(); ++j)
      fit.basis_mm.block<3, 1>(3 * k, static_cast<Eigen::Index>(j)) =
          c.columns_mm.block<3, 1>(3 * rows[static_cast<size_t>(k)], cols[j]);
  }
  FinishFit(fit, options);
  return fit;
}

namespace {

// The per-frame answer without priors (the baseline): bounded least squares, warm-started by
// the previous frame, held across gaps.
Eigen::MatrixXd PerFrameFit(const Eigen::MatrixXd& h, const Eigen::MatrixXd& bd,
                            const std::vector<bool>& valid, long* iterations) {
  const Eigen::Index t = h.rows();
  const Eigen::VectorXd lo = Eigen::VectorXd::Zero(t), hi = Eigen::VectorXd::Ones(t);
  const Eigen::LDLT<Eigen::MatrixXd> free_solve(h);  // the answer when no bound is active
  Eigen::MatrixXd w(t, bd.cols());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(t);
  for (Eigen::Index f = 0; f < bd.cols(); ++f) {
    if (!valid[static_cast<size_t>(f)]) {
      w.col(f) = x;
      continue;
    }
    int it = 0;
    const Eigen::VectorXd unbounded = free_solve.solve(bd.col(f));
    if ((unbounded.array() >= 0).all() && (unbounded.array() <= 1).all()) {
      x = unbounded;
    } else {
      x = BoundedLeastSquares(h, bd.col(f), lo, hi, x, &it);
    }
    *iterations += it;
    w.col(f) = x;
  }
  return w;
}

}  // namespace

// C = A B for the t x t matrices of an ADMM iteration (t <= 64) and a t x frames B, single
// precision, column-major. On a processor with AVX2 and FMA (checked at run time): A kept padded
// to 64 rows, each column of C built in eight 8-wide registers over the t columns of A (the
// compiler cannot keep them in registers on its own); elsewhere, or for more targets, Eigen's
// product for the build's baseline instruction set.
class ModeProduct {
 public:
  explicit ModeProduct(const Eigen::MatrixXf& a) : a_(a) {
#if defined(__x86_64__)
    if (a.rows() <= 64 && HasAvx2Fma()) {
      padded_ = Eigen::MatrixXf::Zero(64, a.cols());
      padded_.topRows(a.rows()) = a;
    }
#endif
  }
  void operator()(const Eigen::MatrixXf& b, Eigen::MatrixXf& c) const {
    c.resize(a_.rows(), b.cols());
#if defined(__x86_64__)
    if (padded_.size()) {
      Avx2(padded_.data(), a_.rows(), b.data(), b.cols(), c.data());
      return;
    }
#endif
    c.noalias() = a_ * b;
  }

 private:
#if defined(__x86_64__)
  static bool HasAvx2Fma() {
    static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return has;
  }
  __attribute__((target("avx2,fma"))) static void Avx2(const float* a, Eigen::Index t,
                                                       const float* b, Eigen::Index frames,
                                                       float* c) {
    const int blocks = static_cast<int>((t + 7) / 8);
    float column[64];
    for (Eigen::Index f = 0; f < frames; ++f) {
      __m256 acc[8];
      for (int r = 0; r < 8; ++r) acc[r] = _mm256_setzero_ps();
      const float* in = b + f * t;
      for (Eigen::Index j = 0; j < t; ++j) {
        const __m256 bj = _mm256_set1_ps(in[j]);
        const float* aj = a + j * 64;
        for (int r = 0; r < 8; ++r)
          if (r < blocks) acc[r] = _mm256_fmadd_ps(_mm256_loadu_ps(aj + 8 * r), bj, acc[r]);
      }
      for (int r = 0; r < blocks; ++r) _mm256_storeu_ps(column + 8 * r, acc[r]);
      for (Eigen::Index i = 0; i < t; ++i) c[f * t + i] = column[i];
    }
  }
#endif

  Eigen::MatrixXf a_, padded_;
};

// The spacetime problem by ADMM (Boyd et al. 2011, over-relaxed): x-steps solve
// (H + rho I) x = r exactly, where H = blockdiag(M) + beta L (L the path graph's Laplacian over
// the frames): in the eigenbasis of M every mode is one tridiagonal system over the frames (the
// neighbours' coupling is beta times the identity), so a step costs two products with the
// eigenvectors and a Thomas sweep per mode; z-steps clip to the bounds. A gap frame keeps M with
// its data term evaluated at the current iterate, so that at the fixed point the gap has no pull
// of its own (what the ridge-only block of the exact problem says) and one factorisation serves
// every frame. The iterations run in single precision (the eigenvectors and the factors are
// computed in double): the weights are wanted to 1e-3, twice as many fit in a vector register.
class SpacetimeAdmm {
 public:
  SpacetimeAdmm(const Eigen::MatrixXd& m, const Eigen::MatrixXd& ata, double ridge,
                const Eigen::MatrixXd& bd, const std::vector<bool>& valid, double sparsity,
                double beta)
      : beta_(static_cast<float>(beta)) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(m);
    const Eigen::MatrixXd q = eig.eigenvectors();
    lambda_ = eig.eigenvalues().cwiseMax(1e-12);
    // The penalty between the data's mean curvature and the smoothness's (measured on the bench's
    // performances: the iterations and the weight error both near their least there).
    rho_ = std::sqrt(lambda_.mean() * std::max(beta, 1e-3 * lambda_.mean()));
    q_ = q.cast<float>();
    qt_ = q.transpose().cast<float>();
    by_q_.emplace(q_);
    by_qt_.emplace(qt_);
    gap_data_ = (ata - ridge * Eigen::MatrixXd::Identity(ata.rows(), ata.cols())).cast<float>();
    // Q'(B'd - s) of the frames with markers, the constant part of every right-hand side.
    const Eigen::MatrixXd linear = bd.array() - sparsity;
    constant_ = (q.transpose() * linear).cast<float>();
    sparsity_in_modes_ =
        (q.transpose() * Eigen::VectorXd::Constant(m.rows(), sparsity)).cast<float>();
    for (size_t f = 0; f < valid.size(); ++f)
      if (!valid[f]) gaps_.push_back(static_cast<Eigen::Index>(f));
    Factor(bd.cols());
  }

  // Solves from (z, u), the bounds per entry in [0, hi]; returns the iterations used.
  int Solve(Eigen::MatrixXd& z_out, Eigen::MatrixXd& u_out, const Eigen::MatrixXd& hi_in,
            double tolerance, int max_iterations) {
    const Eigen::Index t = z_out.rows(), frames = z_out.cols();
    Eigen::MatrixXf z = z_out.cast<float>(), u = u_out.cast<float>(), x(t, frames);
    const Eigen::MatrixXf hi = hi_in.cast<float>();
    const float rho = static_cast<float>(rho_), tol = static_cast<float>(tolerance);
    constexpr float kAlpha = 1.6f;
    int it = 0;
    for (; it < max_iterations; ++it) {
      // Y = Q'(rho (z - u) - q); a gap's data term at z.
      r_ = rho * (z - u);
      (*by_qt_)(r_, y_);
      y_ += constant_;
      for (const Eigen::Index f : gaps_)
        y_.col(f) = qt_ * (rho * (z.col(f) - u.col(f)) + gap_data_ * z.col(f)) - sparsity_in_modes_;
      Thomas();
      (*by_q_)(y_, x);
      xh_ = kAlpha * x + (1 - kAlpha) * z;
      zn_ = (xh_ + u).cwiseMax(0.0f).cwiseMin(hi);
      u += xh_ - zn_;
      const float primal = (x - zn_).cwiseAbs().maxCoeff();
      const float change = (zn_ - z).cwiseAbs().maxCoeff();
      z.swap(zn_);
      if (primal < tol && change < tol) break;
    }
    z_out = z.cast<double>();
    u_out = u.cast<double>();
    return it + 1;
  }

 private:
  // The Thomas factors of every mode: 1 / the pivots of (lambda_j + c_f beta + rho) on the
  // diagonal and -beta beside it.
  void Factor(Eigen::Index frames) {
    const Eigen::Index t = lambda_.size();
    Eigen::MatrixXd inv(t, frames);
    const double beta = beta_;
    for (Eigen::Index f = 0; f < frames; ++f) {
      const double c = (f > 0 ? 1.0 : 0.0) + (f + 1 < frames ? 1.0 : 0.0);
      Eigen::ArrayXd m = lambda_.array() + c * beta + rho_;
      if (f > 0) m -= beta * beta * inv.col(f - 1).array();
      inv.col(f) = m.inverse().matrix();
    }
    inv_m_ = inv.cast<float>();
    y_.resize(t, frames);
  }

  // y_ = (Lambda + beta L + rho I)^-1 y_, mode by mode (all modes of a frame at once).
  void Thomas() {
    const Eigen::Index frames = y_.cols();
    y_.col(0).array() *= inv_m_.col(0).array();
    for (Eigen::Index f = 1; f < frames; ++f)
      y_.col(f) = ((y_.col(f) + beta_ * y_.col(f - 1)).array() * inv_m_.col(f).array()).matrix();
    for (Eigen::Index f = frames - 2; f >= 0; --f)
      y_.col(f) += beta_ * (inv_m_.col(f).array() * y_.col(f + 1).array()).matrix();
  }

  const float beta_;
  Eigen::MatrixXf q_, qt_, gap_data_, constant_, inv_m_, y_, r_, xh_, zn_;
  std::optional<ModeProduct> by_q_, by_qt_;
  Eigen::VectorXf sparsity_in_modes_;
  Eigen::VectorXd lambda_;
  double rho_ = 1;
  std::vector<Eigen::Index> gaps_;
};

Eigen::MatrixXd FitFaceWeights(const FaceFit& fit, const Eigen::MatrixXd& markers_mm,
                               double rate_hz, FitStats* stats) {
  const FitOptions& o = fit.options;
  const Eigen::Index t = fit.basis_mm.cols(), n = static_cast<Eigen::Index>(fit.markers.size());
  const Eigen::Index frames = markers_mm.cols();
  // The markers' displacements from rest, and B'd per frame (0 in a gap).
  Eigen::MatrixXd d(3 * n, frames), bd = Eigen::MatrixXd::Zero(t, frames);
  std::vector<bool> valid(static_cast<size_t>(frames));
  for (Eigen::Index f = 0; f < frames; ++f) {
    for (Eigen::Index k = 0; k < n; ++k)
      d.block<3, 1>(3 * k, f) = markers_mm.block<3, 1>(3 * fit.markers[static_cast<size_t>(k)], f) -
                                fit.rest_mm.segment<3>(3 * k);
    valid[static_cast<size_t>(f)] = d.col(f).allFinite();
    if (valid[static_cast<size_t>(f)]) bd.col(f).noalias() = fit.basis_mm.transpose() * d.col(f);
  }
  Eigen::MatrixXd ata = fit.basis_mm.transpose() * fit.basis_mm;
  ata.diagonal().array() += fit.ridge;
  long iterations = 0;
  int sweeps = 0, deactivated = 0;
  Eigen::MatrixXd w;
  if (!o.priors) {
    w = PerFrameFit(ata, bd, valid, &iterations);
  } else {
    Eigen::MatrixXd prior = Eigen::MatrixXd::Zero(t, t);
    for (const auto& [l, r] : fit.mirrored) {
      prior(l, l) += o.symmetry;
      prior(r, r) += o.symmetry;
      prior(l, r) -= o.symmetry;
      prior(r, l) -= o.symmetry;
    }
    const double beta = frames > 1 ? o.smoothness * std::pow(rate_hz / 120.0, 2) : 0.0;
    // H per frame: the data term where the markers are (a gap has the ridge only), the priors,
    // and beta for each neighbouring frame.
    Eigen::MatrixXd hs[2][3];
    for (int v = 0; v < 2; ++v) {
      for (int c = 0; c < 3; ++c) {
        hs[v][c] = (v ? ata : Eigen::MatrixXd(fit.ridge * Eigen::MatrixXd::Identity(t, t))) + prior;
        hs[v][c].diagonal().array() += c * beta;
      }
    }
    const Eigen::VectorXd lo = Eigen::VectorXd::Zero(t);
    Eigen::MatrixXd hi = Eigen::MatrixXd::Ones(t, frames);
    // Start from each frame on its own (with the sparsity and symmetry, without the neighbours):
    // the sweeps then only have to spread the smoothness.
    if (o.solver == SpacetimeSolver::kAdmm) {
      w = Eigen::MatrixXd::Zero(t, frames);  // ADMM's iterations cost less than that start
    } else {
      Eigen::MatrixXd start = bd;
      start.colwise() -= Eigen::VectorXd::Constant(t, o.sparsity);
      w = PerFrameFit(ata + prior, start, valid, &iterations);
    }
    std::optional<SpacetimeAdmm> admm;
    Eigen::MatrixXd u = Eigen::MatrixXd::Zero(t, frames);  // ADMM's scaled duals
    if (o.solver == SpacetimeSolver::kAdmm)
      admm.emplace(ata + prior, ata, fit.ridge, bd, valid, o.sparsity, beta);
    auto solve = [&] {
      if (admm) {
        iterations = admm->Solve(w, u, hi, o.tolerance, o.max_iterations);
        sweeps += static_cast<int>(iterations);
        return;
      }
      for (int sweep = 0; sweep < o.max_sweeps; ++sweep) {
        ++sweeps;
        double change = 0;
        iterations = 0;
        for (Eigen::Index i = 0; i < frames; ++i) {
          const Eigen::Index f = sweep % 2 ? frames - 1 - i : i;  // alternate directions
          const int v = valid[static_cast<size_t>(f)] ? 1 : 0;
          Eigen::VectorXd g = bd.col(f) - Eigen::VectorXd::Constant(t, o.sparsity);
          int c = 0;
          if (f > 0) g += beta * w.col(f - 1), ++c;
          if (f + 1 < frames) g += beta * w.col(f + 1), ++c;
          int it = 0;
          const Eigen::VectorXd x = BoundedLeastSquares(hs[v][c], g, lo, hi.col(f), w.col(f), &it);
          iterations += it;
          change = std::max(change, (x - w.col(f)).cwiseAbs().maxCoeff());
          w.col(f) = x;
        }
        if (change < o.tolerance) break;
      }
    };
    solve();
    // Where both shapes of a pair are active, the weaker is held at 0 in that frame and the
    // rest solved again; a pair the new solution makes active somewhere else is treated the
    // same, a few rounds at most (one is usually enough).
    constexpr double kActive = 1e-6;
    for (int round = 0; o.exclusive && round < 4; ++round) {
      int now = 0;
      for (Eigen::Index f = 0; f < frames; ++f) {
        for (const auto& [a, b] : fit.antagonists) {
          if (std::min(w(a, f), w(b, f)) <= kActive) continue;
          hi(w(a, f) < w(b, f) ? a : b, f) = 0.0;
          ++now;
        }
      }
      if (now == 0) break;
      deactivated += now;
      w = w.cwiseMin(hi);
      solve();
    }
  }
  double sq = 0, count = 0;
  for (Eigen::Index f = 0; f < frames; ++f) {
    if (!valid[static_cast<size_t>(f)]) continue;
    sq += (fit.basis_mm * w.col(f) - d.col(f)).squaredNorm();
    count += static_cast<double>(3 * n);
  }
  if (stats) {
    stats->rms_residual_mm = count > 0 ? std::sqrt(sq / count) : 0.0;
    stats->mean_iterations =
        static_cast<double>(iterations) / static_cast<double>(std::max<Eigen::Index>(1, frames));
    stats->sweeps = sweeps;
    stats->deactivated = deactivated;
  }
  return w;
}

}  // namespace facemo::synth
