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

const std::vector<ShapeRecipe>& PresetRecipes() {
  using R = ShapeRecipe;
  static const std::vector<R> recipes = {
      // VRM 1.0 presets: the five vowels, the expressions, the blinks.
      R{"aa", {{"jawOpen", 0.7}, {"mouthLowerDownLeft", 0.3}, {"mouthLowerDownRight", 0.3}}},
      R{"ih", {{"jawOpen", 0.25}, {"mouthStretchLeft", 0.4}, {"mouthStretchRight", 0.4}}},
      R{"ou", {{"mouthPucker", 0.8}, {"jawOpen", 0.15}}},
      R{"ee",
        {{"jawOpen", 0.2},
         {"mouthSmileLeft", 0.3},
         {"mouthSmileRight", 0.3},
         {"mouthStretchLeft", 0.3},
         {"mouthStretchRight", 0.3}}},
      R{"oh", {{"mouthFunnel", 0.6}, {"jawOpen", 0.4}}},
      R{"happy",
        {{"mouthSmileLeft", 0.8},
         {"mouthSmileRight", 0.8},
         {"cheekSquintLeft", 0.4},
         {"cheekSquintRight", 0.4}}},
      R{"angry",
        {{"browDownLeft", 0.8},
         {"browDownRight", 0.8},
         {"mouthPressLeft", 0.3},
         {"mouthPressRight", 0.3}}},
      R{"sad", {{"browInnerUp", 0.8}, {"mouthFrownLeft", 0.6}, {"mouthFrownRight", 0.6}}},
      R{"relaxed",
        {{"mouthSmileLeft", 0.4},
         {"mouthSmileRight", 0.4},
         {"eyeSquintLeft", 0.3},
         {"eyeSquintRight", 0.3}}},
      R{"surprised",
        {{"browInnerUp", 0.7},
         {"browOuterUpLeft", 0.7},
         {"browOuterUpRight", 0.7},
         {"eyeWideLeft", 0.5},
         {"eyeWideRight", 0.5},
         {"jawOpen", 0.3}}},
      R{"blink", {{"eyeBlinkLeft", 1.0}, {"eyeBlinkRight", 1.0}}},
      R{"blinkLeft", {{"eyeBlinkLeft", 1.0}}},
      R{"blinkRight", {{"eyeBlinkRight", 1.0}}},
      // Oculus visemes (Ready Player Me, Character Creator).
      R{"viseme_PP", {{"mouthClose", 0.5}, {"mouthPressLeft", 0.5}, {"mouthPressRight", 0.5}}},
      R{"viseme_FF",
        {{"mouthRollLower", 0.6}, {"mouthUpperUpLeft", 0.2}, {"mouthUpperUpRight", 0.2}}},
      R{"viseme_aa", {{"jawOpen", 0.7}, {"mouthLowerDownLeft", 0.3}, {"mouthLowerDownRight", 0.3}}},
      R{"viseme_E", {{"jawOpen", 0.3}, {"mouthStretchLeft", 0.3}, {"mouthStretchRight", 0.3}}},
      R{"viseme_I", {{"jawOpen", 0.2}, {"mouthStretchLeft", 0.4}, {"mouthStretchRight", 0.4}}},
      R{"viseme_O", {{"mouthFunnel", 0.6}, {"jawOpen", 0.4}}},
      R{"viseme_U", {{"mouthPucker", 0.8}, {"jawOpen", 0.15}}},
  };
  return recipes;
}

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
  // Each column: one calibrated shape, or a preset's mix of them (-1 - its recipe's index).
  std::vector<Eigen::Index> cols;
  auto has = [&](const std::string& t) {
    return std::find(head_targets.begin(), head_targets.end(), t) != head_targets.end();
  };
  for (const auto& t : head_targets) {
    if (std::find(fit.targets.begin(), fit.targets.end(), t) != fit.targets.end()) continue;
    const auto it = std::find(c.shapes.begin(), c.shapes.end(), t);
    if (it != c.shapes.end()) {
      fit.targets.push_back(t);
      cols.push_back(it - c.shapes.begin());
      continue;
    }
    const auto& recipes = PresetRecipes();
    const auto r = std::find_if(recipes.begin(), recipes.end(),
                                [&](const ShapeRecipe& x) { return x.name == t; });
    if (r == recipes.end()) continue;
    bool calibrated = true, head_has_one = false;
    for (const auto& [shape, w] : r->arkit) {
      calibrated &= std::find(c.shapes.begin(), c.shapes.end(), shape) != c.shapes.end();
      head_has_one |= has(shape);
    }
    if (!calibrated || head_has_one) continue;
    fit.targets.push_back(t);
    fit.composite.push_back(t);
    cols.push_back(-1 - (r - recipes.begin()));
  }
  if (cols.empty())
    throw Error("the head has none of the calibration's " + std::to_string(c.shapes.size()) +
                " shapes (" + (c.shapes.empty() ? std::string() : c.shapes.front()) +
                ", ...): it needs ARKit-named targets");
  fit.rest_mm.resize(3 * n);
  fit.basis_mm.resize(3 * n, static_cast<Eigen::Index>(cols.size()));
  for (Eigen::Index k = 0; k < n; ++k) {
    fit.rest_mm.segment<3>(3 * k) = c.rest_mm.segment<3>(3 * rows[static_cast<size_t>(k)]);
    for (size_t j = 0; j < cols.size(); ++j) {
      Eigen::Vector3d column = Eigen::Vector3d::Zero();
      if (cols[j] >= 0) {
        column = c.columns_mm.block<3, 1>(3 * rows[static_cast<size_t>(k)], cols[j]);
      } else {
        for (const auto& [shape, w] : PresetRecipes()[static_cast<size_t>(-1 - cols[j])].arkit)
          column += w * c.columns_mm.block<3, 1>(
                            3 * rows[static_cast<size_t>(k)],
                            std::find(c.shapes.begin(), c.shapes.end(), shape) - c.shapes.begin());
      }
      fit.basis_mm.block<3, 1>(3 * k, static_cast<Eigen::Index>(j)) = column;
    }
  }
  FinishFit(fit, options);
  return fit;
}

namespace {

// The lips' contact term of a fit (FitContacts) in normal-equation form, and its frames.
struct ContactTerm {
  Eigen::MatrixXd h;  // strength C'C
  Eigen::VectorXd g;  // strength C'c
  std::vector<char> at;
  bool any = false;
  bool At(Eigen::Index f) const { return any && at[static_cast<size_t>(f)]; }
};

ContactTerm MakeContactTerm(const FitContacts* c, Eigen::Index targets, Eigen::Index frames) {
  ContactTerm term;
  term.at.assign(static_cast<size_t>(frames), 0);
  if (c == nullptr || c->frames.empty()) return term;
  if (c->rows_mm.cols() != targets || c->target_mm.size() != c->rows_mm.rows())
    throw Error("FitFaceWeights: the lip contacts do not match the fit's targets");
  term.h = c->strength * c->rows_mm.transpose() * c->rows_mm;
  term.g = c->strength * c->rows_mm.transpose() * c->target_mm;
  for (const Eigen::Index f : c->frames)
    if (f >= 0 && f < frames) term.at[static_cast<size_t>(f)] = 1, term.any = true;
  return term;
}

// The per-frame answer without priors (the baseline): bounded least squares, warm-started by
// the previous frame, held across gaps.
Eigen::MatrixXd PerFrameFit(const Eigen::MatrixXd& h, const Eigen::MatrixXd& bd,
                            const std::vector<bool>& valid, const ContactTerm& contact,
                            long* iterations) {
  const Eigen::Index t = h.rows();
  const Eigen::VectorXd lo = Eigen::VectorXd::Zero(t), hi = Eigen::VectorXd::Ones(t);
  const Eigen::LDLT<Eigen::MatrixXd> free_solve(h);  // the answer when no bound is active
  const Eigen::MatrixXd hc = contact.any ? Eigen::MatrixXd(h + contact.h) : h;
  Eigen::MatrixXd w(t, bd.cols());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(t);
  for (Eigen::Index f = 0; f < bd.cols(); ++f) {
    if (!valid[static_cast<size_t>(f)]) {
      w.col(f) = x;
      continue;
    }
    int it = 0;
    if (contact.At(f)) {
      x = BoundedLeastSquares(hc, bd.col(f) + contact.g, lo, hi, x, &it);
      *iterations += it;
      w.col(f) = x;
      continue;
    }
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

// The two steps of an ADMM iteration (SpacetimeAdmm below) for one frame, on columns padded to a
// multiple of 8 rows (the padding held at 0): portable (Eigen), or on a processor with AVX2 and
// FMA (checked at run time) with the frame's column kept in 8-wide registers from the product
// with the eigenvectors to the clip (the compiler cannot keep them there on its own). Forward:
// y = inv .* (Q' in + add + beta prev). Backward: y += beta inv .* next, x = Q y, over-relaxed by
// alpha, clipped to [0, hi] into z, the dual u moved; the largest |x - z| and change of z returned.
class FrameSteps {
 public:
  static Eigen::Index Padded(Eigen::Index t) { return (t + 7) / 8 * 8; }

  FrameSteps(const Eigen::MatrixXd& q, bool vectorized) : t_(q.rows()), tp_(Padded(q.rows())) {
    q_ = Eigen::MatrixXf::Zero(tp_, tp_);
    qt_ = Eigen::MatrixXf::Zero(tp_, tp_);
    q_.topLeftCorner(t_, t_) = q.cast<float>();
    qt_.topLeftCorner(t_, t_) = q.transpose().cast<float>();
#if defined(__x86_64__)
    avx2_ =
        vectorized && tp_ <= 64 && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    (void)vectorized;
#endif
  }
  bool vectorized() const { return avx2_; }

  void Forward(const float* in, const float* add, const float* prev, const float* inv, float beta,
               float* y) const {
#if defined(__x86_64__)
    if (avx2_) return ForwardAvx2(qt_.data(), t_, tp_, in, add, prev, inv, beta, y);
#endif
    Vec out(y, tp_);
    out.noalias() = qt_.leftCols(t_) * ConstVec(in, t_);
    out += ConstVec(add, tp_);
    if (prev) out += beta * ConstVec(prev, tp_);
    out.array() *= ConstVec(inv, tp_).array();
  }

  void Backward(float* y, const float* next, const float* inv, float beta, float alpha, float* z,
                float* u, const float* hi, float* primal, float* change) const {
#if defined(__x86_64__)
    if (avx2_)
      return BackwardAvx2(q_.data(), t_, tp_, y, next, inv, beta, alpha, z, u, hi, primal, change);
#endif
    Vec yv(y, tp_), zv(z, tp_), uv(u, tp_);
    if (next) yv += beta * (ConstVec(inv, tp_).array() * ConstVec(next, tp_).array()).matrix();
    const Eigen::VectorXf x = q_.leftCols(t_) * yv.head(t_);
    const Eigen::VectorXf xh = alpha * x + (1 - alpha) * zv;
    const Eigen::VectorXf zn = (xh + uv).cwiseMax(0.0f).cwiseMin(ConstVec(hi, tp_));
    uv += xh - zn;
    *primal = std::max(*primal, (x - zn).cwiseAbs().maxCoeff());
    *change = std::max(*change, (zn - zv).cwiseAbs().maxCoeff());
    zv = zn;
  }

 private:
  using Vec = Eigen::Map<Eigen::VectorXf>;
  using ConstVec = Eigen::Map<const Eigen::VectorXf>;

#if defined(__x86_64__)
  // acc = A b over the first t columns of A (tp x tp, column-major).
  __attribute__((target("avx2,fma"), always_inline)) static inline void Product(
      const float* a, Eigen::Index t, Eigen::Index tp, const float* b, __m256* acc) {
    const int blocks = static_cast<int>(tp / 8);
    for (int r = 0; r < 8; ++r) acc[r] = _mm256_setzero_ps();
    for (Eigen::Index j = 0; j < t; ++j) {
      const __m256 bj = _mm256_set1_ps(b[j]);
      const float* aj = a + j * tp;
      for (int r = 0; r < 8; ++r)
        if (r < blocks) acc[r] = _mm256_fmadd_ps(_mm256_loadu_ps(aj + 8 * r), bj, acc[r]);
    }
  }
  __attribute__((target("avx2,fma"))) static void ForwardAvx2(const float* qt, Eigen::Index t,
                                                              Eigen::Index tp, const float* in,
                                                              const float* add, const float* prev,
                                                              const float* inv, float beta,
                                                              float* y) {
    __m256 acc[8];
    Product(qt, t, tp, in, acc);
    const __m256 b = _mm256_set1_ps(beta);
    for (int r = 0; r < static_cast<int>(tp / 8); ++r) {
      __m256 v = _mm256_add_ps(acc[r], _mm256_loadu_ps(add + 8 * r));
      if (prev) v = _mm256_fmadd_ps(b, _mm256_loadu_ps(prev + 8 * r), v);
      _mm256_storeu_ps(y + 8 * r, _mm256_mul_ps(v, _mm256_loadu_ps(inv + 8 * r)));
    }
  }
  __attribute__((target("avx2,fma"))) static void BackwardAvx2(const float* q, Eigen::Index t,
                                                               Eigen::Index tp, float* y,
                                                               const float* next, const float* inv,
                                                               float beta, float alpha, float* z,
                                                               float* u, const float* hi,
                                                               float* primal, float* change) {
    const int blocks = static_cast<int>(tp / 8);
    if (next) {
      const __m256 b = _mm256_set1_ps(beta);
      for (int r = 0; r < blocks; ++r) {
        const __m256 scale = _mm256_mul_ps(b, _mm256_loadu_ps(inv + 8 * r));
        _mm256_storeu_ps(y + 8 * r, _mm256_fmadd_ps(scale, _mm256_loadu_ps(next + 8 * r),
                                                    _mm256_loadu_ps(y + 8 * r)));
      }
    }
    __m256 acc[8];
    Product(q, t, tp, y, acc);
    const __m256 a = _mm256_set1_ps(alpha), keep = _mm256_set1_ps(1 - alpha);
    const __m256 zero = _mm256_setzero_ps(), sign = _mm256_set1_ps(-0.0f);
    __m256 pm = zero, cm = zero;
    for (int r = 0; r < blocks; ++r) {
      const __m256 zr = _mm256_loadu_ps(z + 8 * r), ur = _mm256_loadu_ps(u + 8 * r);
      const __m256 xh = _mm256_fmadd_ps(a, acc[r], _mm256_mul_ps(keep, zr));
      const __m256 zn =
          _mm256_min_ps(_mm256_max_ps(_mm256_add_ps(xh, ur), zero), _mm256_loadu_ps(hi + 8 * r));
      _mm256_storeu_ps(u + 8 * r, _mm256_add_ps(ur, _mm256_sub_ps(xh, zn)));
      pm = _mm256_max_ps(pm, _mm256_andnot_ps(sign, _mm256_sub_ps(acc[r], zn)));
      cm = _mm256_max_ps(cm, _mm256_andnot_ps(sign, _mm256_sub_ps(zn, zr)));
      _mm256_storeu_ps(z + 8 * r, zn);
    }
    float p[8], c[8];
    _mm256_storeu_ps(p, pm);
    _mm256_storeu_ps(c, cm);
    for (int i = 0; i < 8; ++i)
      *primal = std::max(*primal, p[i]), *change = std::max(*change, c[i]);
  }
#endif

  Eigen::Index t_, tp_;
  Eigen::MatrixXf q_, qt_;
  bool avx2_ = false;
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
// An iteration is two passes over the frames (FrameSteps): forwards, the right-hand side into the
// modes and Thomas' elimination; backwards, the substitution, back out of the modes, the clip and
// the dual update.
class SpacetimeAdmm {
 public:
  SpacetimeAdmm(const Eigen::MatrixXd& m, const Eigen::MatrixXd& ata, double ridge,
                const Eigen::MatrixXd& bd, const std::vector<bool>& valid, double sparsity,
                double beta, bool vectorized)
      : beta_(static_cast<float>(beta)), valid_(valid), t_(m.rows()), tp_(FrameSteps::Padded(t_)) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(m);
    const Eigen::MatrixXd q = eig.eigenvectors();
    lambda_ = eig.eigenvalues().cwiseMax(1e-12);
    // The penalty between the data's mean curvature and the smoothness's (measured on the bench's
    // performances: the iterations and the weight error both near their least there).
    rho_ = std::sqrt(lambda_.mean() * std::max(beta, 1e-3 * lambda_.mean()));
    steps_.emplace(q, vectorized);
    gap_data_ = (ata - ridge * Eigen::MatrixXd::Identity(ata.rows(), ata.cols())).cast<float>();
    // Q'(B'd - s) of the frames with markers, the constant part of every right-hand side; a
    // gap's is -Q's.
    const Eigen::Index frames = bd.cols();
    const Eigen::MatrixXd qt = q.transpose();
    const Eigen::VectorXd s_modes = qt * Eigen::VectorXd::Constant(t_, sparsity);
    gap_constant_ = Eigen::VectorXf::Zero(tp_);
    gap_constant_.head(t_) = -s_modes.cast<float>();
    constant_ = Eigen::MatrixXf::Zero(tp_, frames);
    for (Eigen::Index f = 0; f < frames; ++f)
      constant_.col(f).head(t_) = (qt * bd.col(f) - s_modes).cast<float>();
    Factor(frames);
    // The iterates: weights, scaled duals and bounds, 0 in the padding.
    z_ = Eigen::MatrixXf::Zero(tp_, frames);
    u_ = z_;
    hi_ = Eigen::MatrixXf::Zero(tp_, frames);
    hi_.topRows(t_).setOnes();
  }

  // The lips' contact term (ContactTerm) in the z-step of its frames: there z is the bounded
  // least-squares prox of the term instead of the clip.
  void SetContacts(const ContactTerm* contact) {
    contact_ = contact && contact->any ? contact : nullptr;
    if (!contact_) return;
    contact_h_ = contact_->h + rho_ * Eigen::MatrixXd::Identity(t_, t_);
  }
  // Holds target i at 0 in frame f from the next Solve on.
  void Hold(Eigen::Index i, Eigen::Index f) { hi_(i, f) = z_(i, f) = 0.0f; }
  // The weights (targets x frames).
  void Weights(Eigen::MatrixXd& w) const { w = z_.topRows(t_).cast<double>(); }

  // Iterates from where the last Solve stopped (from 0 at first); returns the iterations used.
  int Solve(double tolerance, int max_iterations) {
    const Eigen::Index frames = z_.cols();
    Eigen::MatrixXf &z = z_, &u = u_;
    const Eigen::MatrixXf& hi = hi_;
    const float rho = static_cast<float>(rho_), tol = static_cast<float>(tolerance);
    constexpr float kAlpha = 1.6f;
    Eigen::VectorXf in(tp_), z_old(tp_), u_old(tp_);
    int it = 0;
    for (; it < max_iterations; ++it) {
      // Forwards: Y = Q'(rho (z - u)) + Q'(B'd - s) (a gap's data term at z), eliminated.
      for (Eigen::Index f = 0; f < frames; ++f) {
        in = rho * (z.col(f) - u.col(f));
        const bool valid = valid_[static_cast<size_t>(f)];
        if (!valid) in.head(t_).noalias() += gap_data_ * z.col(f).head(t_);
        steps_->Forward(in.data(), valid ? constant_.col(f).data() : gap_constant_.data(),
                        f > 0 ? y_.col(f - 1).data() : nullptr, inv_m_.col(f).data(), beta_,
                        y_.col(f).data());
      }
      // Backwards: substituted, x = Q Y, over-relaxed, clipped, the duals moved.
      float primal = 0, change = 0;
      for (Eigen::Index f = frames - 1; f >= 0; --f) {
        const bool contact = contact_ && contact_->At(f);
        if (contact) z_old = z.col(f), u_old = u.col(f);
        float p = 0, c = 0;
        steps_->Backward(y_.col(f).data(), f + 1 < frames ? y_.col(f + 1).data() : nullptr,
                         inv_m_.col(f).data(), beta_, kAlpha, z.col(f).data(), u.col(f).data(),
                         hi.col(f).data(), contact ? &p : &primal, contact ? &c : &change);
        if (contact) ContactStep(f, kAlpha, z_old, u_old, &primal, &change);
      }
      if (primal < tol && change < tol) break;
    }
    return it + 1;
  }

 private:
  // The Thomas factors of every mode: 1 / the pivots of (lambda_j + c_f beta + rho) on the
  // diagonal and -beta beside it (0 in the padding).
  void Factor(Eigen::Index frames) {
    inv_m_ = Eigen::MatrixXf::Zero(tp_, frames);
    const double beta = beta_;
    Eigen::ArrayXd inv = Eigen::ArrayXd::Zero(t_);
    for (Eigen::Index f = 0; f < frames; ++f) {
      const double c = (f > 0 ? 1.0 : 0.0) + (f + 1 < frames ? 1.0 : 0.0);
      inv = (lambda_.array() + c * beta + rho_ - beta * beta * inv).inverse();
      inv_m_.col(f).head(t_) = inv.cast<float>().matrix();
    }
    y_ = Eigen::MatrixXf::Zero(tp_, frames);
  }

  // The z-step of a contact frame, after Backward has clipped it: the over-relaxed x-hat is
  // recovered from the dual's change, v = x-hat + u, z = argmin 1/2 z'(H_c + rho I) z -
  // (g_c + rho v)'z over the box (the term's prox), u = v - z.
  void ContactStep(Eigen::Index f, float alpha, const Eigen::VectorXf& z_old,
                   const Eigen::VectorXf& u_old, float* primal, float* change) {
    const Eigen::VectorXd zo = z_old.head(t_).cast<double>();
    const Eigen::VectorXd xh =
        (u_.col(f).head(t_) - u_old.head(t_) + z_.col(f).head(t_)).cast<double>();
    const Eigen::VectorXd v = xh + u_old.head(t_).cast<double>();
    const Eigen::VectorXd z =
        BoundedLeastSquares(contact_h_, contact_->g + rho_ * v, Eigen::VectorXd::Zero(t_),
                            hi_.col(f).head(t_).cast<double>(), zo);
    const Eigen::VectorXd x = (xh - (1 - alpha) * zo) / alpha;
    *primal = std::max(*primal, static_cast<float>((x - z).cwiseAbs().maxCoeff()));
    *change = std::max(*change, static_cast<float>((z - zo).cwiseAbs().maxCoeff()));
    z_.col(f).head(t_) = z.cast<float>();
    u_.col(f).head(t_) = (v - z).cast<float>();
  }

  const float beta_;
  const std::vector<bool>& valid_;
  const Eigen::Index t_, tp_;
  std::optional<FrameSteps> steps_;
  Eigen::MatrixXf gap_data_, constant_, inv_m_, y_, z_, u_, hi_;
  Eigen::VectorXf gap_constant_;
  Eigen::VectorXd lambda_;
  double rho_ = 1;
  const ContactTerm* contact_ = nullptr;
  Eigen::MatrixXd contact_h_;
};

Eigen::MatrixXd FitFaceWeights(const FaceFit& fit, const Eigen::MatrixXd& markers_mm,
                               double rate_hz, FitStats* stats, const FitContacts* contacts) {
  const FitOptions& o = fit.options;
  const Eigen::Index t = fit.basis_mm.cols(), n = static_cast<Eigen::Index>(fit.markers.size());
  const Eigen::Index frames = markers_mm.cols();
  // B'd per frame, d the markers' displacements from rest (0 in a gap).
  auto displacement = [&](Eigen::Index f, Eigen::VectorXd& d) {
    d.resize(3 * n);
    for (Eigen::Index k = 0; k < n; ++k)
      d.segment<3>(3 * k) = markers_mm.block<3, 1>(3 * fit.markers[static_cast<size_t>(k)], f) -
                            fit.rest_mm.segment<3>(3 * k);
    return d.allFinite();
  };
  Eigen::MatrixXd bd = Eigen::MatrixXd::Zero(t, frames);
  std::vector<bool> valid(static_cast<size_t>(frames));
  Eigen::VectorXd d;
  for (Eigen::Index f = 0; f < frames; ++f) {
    valid[static_cast<size_t>(f)] = displacement(f, d);
    if (valid[static_cast<size_t>(f)]) bd.col(f).noalias() = fit.basis_mm.transpose() * d;
  }
  Eigen::MatrixXd ata = fit.basis_mm.transpose() * fit.basis_mm;
  ata.diagonal().array() += fit.ridge;
  const ContactTerm contact = MakeContactTerm(contacts, t, frames);
  long iterations = 0;
  int sweeps = 0, deactivated = 0;
  Eigen::MatrixXd w;
  if (!o.priors) {
    w = PerFrameFit(ata, bd, valid, contact, &iterations);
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
    std::optional<SpacetimeAdmm> admm;
    const Eigen::VectorXd lo = Eigen::VectorXd::Zero(t);
    Eigen::MatrixXd hi;  // Gauss-Seidel's bounds (ADMM keeps its own)
    if (o.solver == SpacetimeSolver::kAdmm) {
      admm.emplace(ata + prior, ata, fit.ridge, bd, valid, o.sparsity, beta, o.vectorized);
      admm->SetContacts(&contact);
    } else {
      // Start from each frame on its own (with the sparsity and symmetry, without the
      // neighbours): the sweeps then only have to spread the smoothness. (ADMM's iterations cost
      // less than that start.)
      hi = Eigen::MatrixXd::Ones(t, frames);
      Eigen::MatrixXd start = bd;
      start.colwise() -= Eigen::VectorXd::Constant(t, o.sparsity);
      w = PerFrameFit(ata + prior, start, valid, contact, &iterations);
    }
    auto solve = [&] {
      if (admm) {
        iterations = admm->Solve(o.tolerance, o.max_iterations);
        sweeps += static_cast<int>(iterations);
        admm->Weights(w);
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
          const Eigen::VectorXd x =
              contact.At(f) ? BoundedLeastSquares(hs[v][c] + contact.h, g + contact.g, lo,
                                                  hi.col(f), w.col(f), &it)
                            : BoundedLeastSquares(hs[v][c], g, lo, hi.col(f), w.col(f), &it);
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
          const Eigen::Index weaker = w(a, f) < w(b, f) ? a : b;
          if (admm)
            admm->Hold(weaker, f);
          else
            hi(weaker, f) = w(weaker, f) = 0.0;
          ++now;
        }
      }
      if (now == 0) break;
      deactivated += now;
      solve();
    }
  }
  double sq = 0, count = 0;
  for (Eigen::Index f = 0; f < frames; ++f) {
    if (!valid[static_cast<size_t>(f)]) continue;
    displacement(f, d);
    sq += (fit.basis_mm * w.col(f) - d).squaredNorm();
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
