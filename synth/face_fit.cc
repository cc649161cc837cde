#include "synth/face_fit.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>

#include "core/error.h"
#include "core/json_io.h"
#include "learn/nnls.h"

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

FaceFit PrepareFaceFit(const FaceMeshGeometry& mesh, const MarkerVertices& map,
                       const std::vector<std::string>& markers, const Eigen::VectorXd& rest_mm,
                       const FitOptions& options) {
  if (rest_mm.size() != 3 * static_cast<Eigen::Index>(markers.size()))
    throw Error("PrepareFaceFit: the rest shape must have 3 values per marker");
  FaceFit fit;
  std::vector<int> vertex;
  for (const auto& [label, v] : map.vertices) {
    const auto it = std::find(markers.begin(), markers.end(), label);
    if (it == markers.end()) {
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
  // Each target's displacement at the marked vertices, brought into marker space.
  std::vector<size_t> used;
  if (map.targets.empty()) {
    for (size_t t = 0; t < mesh.deltas.size(); ++t) used.push_back(t);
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
      fit.basis_mm.block<3, 1>(3 * k, static_cast<Eigen::Index>(c)) = r.transpose() * d / fit.scale;
    }
  }
  const double mean_sq = fit.basis_mm.colwise().squaredNorm().mean();
  fit.ridge = options.ridge * std::max(mean_sq, 1e-12);
  return fit;
}

Eigen::MatrixXd FitFaceWeights(const FaceFit& fit, const Eigen::MatrixXd& markers_mm,
                               FitStats* stats) {
  const Eigen::Index t = fit.basis_mm.cols(), n = static_cast<Eigen::Index>(fit.markers.size());
  Eigen::MatrixXd h = fit.basis_mm.transpose() * fit.basis_mm;
  h.diagonal().array() += fit.ridge;
  const Eigen::VectorXd lo = Eigen::VectorXd::Zero(t), hi = Eigen::VectorXd::Ones(t);
  const Eigen::LDLT<Eigen::MatrixXd> free_solve(h);  // the answer when no bound is active
  Eigen::MatrixXd w(t, markers_mm.cols());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(t), d(3 * n), g(t);
  double sq = 0;
  long iterations = 0;
  for (Eigen::Index f = 0; f < markers_mm.cols(); ++f) {
    for (Eigen::Index k = 0; k < n; ++k)
      d.segment<3>(3 * k) = markers_mm.block<3, 1>(3 * fit.markers[static_cast<size_t>(k)], f) -
                            fit.rest_mm.segment<3>(3 * k);
    if (!d.allFinite()) {  // a gap: hold the previous weights
      w.col(f) = x;
      continue;
    }
    g.noalias() = fit.basis_mm.transpose() * d;
    int it = 0;
    const Eigen::VectorXd unbounded = free_solve.solve(g);
    if ((unbounded.array() >= 0).all() && (unbounded.array() <= 1).all()) {
      x = unbounded;
    } else {
      x = learn::BoundedLeastSquares(h, g, lo, hi, x, &it);
    }
    iterations += it;
    w.col(f) = x;
    sq += (fit.basis_mm * x - d).squaredNorm();
  }
  if (stats) {
    const double count = static_cast<double>(std::max<Eigen::Index>(1, markers_mm.cols() * 3 * n));
    stats->rms_residual_mm = std::sqrt(sq / count);
    stats->mean_iterations = static_cast<double>(iterations) /
                             static_cast<double>(std::max<Eigen::Index>(1, markers_mm.cols()));
  }
  return w;
}

}  // namespace facemo::synth
