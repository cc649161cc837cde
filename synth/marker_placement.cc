#include "synth/marker_placement.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/json_io.h"
#include "core/numbers.h"
#include "core/options.h"
#include "learn/key_visemes.h"
#include "synth/lip_seal.h"
#include "synth/quality.h"

namespace facemo::synth {
namespace {

// Ericson, Real-Time Collision Detection (2005) 5.1.5: the point of triangle abc nearest p.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// The surface point of the mesh nearest p (every triangle; heads have a few thousand) and the
// index of its triangle.
std::pair<Eigen::Vector3d, size_t> NearestSurfacePoint(const FaceMeshGeometry& mesh,
                                                       const Eigen::Vector3d& p) {
  Eigen::Vector3d best = p;
  size_t triangle = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    const Eigen::Vector3d q =
        ClosestPointOnTriangle(p, mesh.rest.row(t[0]).transpose().cast<double>(),
                               mesh.rest.row(t[1]).transpose().cast<double>(),
                               mesh.rest.row(t[2]).transpose().cast<double>());
    const double d = (q - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = q;
      triangle = i;
    }
  }
  return {best, triangle};
}

// A thin-plate spline in 3-D (kernel |x - c|, with an affine part when the centres span space)
// through displacement values at the centres.
struct Spline {
  Eigen::MatrixXd centres;  // 3 x n
  Eigen::MatrixXd weights;  // n x 3
  Eigen::Matrix<double, 4, 3> affine = Eigen::Matrix<double, 4, 3>::Zero();

  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const {
    Eigen::Vector3d out = affine.row(0).transpose() + affine.bottomRows(3).transpose() * x;
    for (Eigen::Index i = 0; i < centres.cols(); ++i)
      out += (x - centres.col(i)).norm() * weights.row(i).transpose();
    return out;
  }
};

Spline FitSpline(const Eigen::MatrixXd& centres, const Eigen::MatrixXd& values) {
  const Eigen::Index n = centres.cols();
  Spline s;
  s.centres = centres;
  Eigen::MatrixXd k(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) k(i, j) = (centres.col(i) - centres.col(j)).norm();
  Eigen::MatrixXd p(n, 4);
  p.col(0).setOnes();
  p.rightCols(3) = centres.transpose();
  Eigen::FullPivHouseholderQR<Eigen::MatrixXd> qr_p(p);
  if (n >= 5 && qr_p.rank() == 4) {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n + 4, n + 4);
    a.topLeftCorner(n, n) = k;
    a.topRightCorner(n, 4) = p;
    a.bottomLeftCorner(4, n) = p.transpose();
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n + 4, 3);
    b.topRows(n) = values;
    const Eigen::MatrixXd x = a.fullPivLu().solve(b);
    s.weights = x.topRows(n);
    s.affine = x.bottomRows(4);
  } else {
    s.weights = k.fullPivLu().solve(values);
  }
  return s;
}

std::string Mm(double v) { return FormatFixed(v, 1) + " mm"; }

}  // namespace

std::pair<std::string, Landmark> ParseLandmark(const std::string& text) {
  const size_t eq = text.find('=');
  const std::string expected =
      "LABEL=VERTEX or LABEL=X,Y,Z (a marker label, then a vertex index or a position in the "
      "mesh's coordinates)";
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw UsageError("--landmark " + text + ": expected " + expected);
  const std::string label = text.substr(0, eq), value = text.substr(eq + 1);
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t comma = value.find(',', start);
    parts.push_back(value.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() == 1) {
    double v = 0;
    if (!ParseNumber(parts[0], v) || v < 0 || v != std::floor(v) ||
        v > std::numeric_limits<int>::max())
      throw UsageError("--landmark " + text + ": expected a vertex index >= 0 after '='");
    return {label, static_cast<int>(v)};
  }
  if (parts.size() == 3) {
    Eigen::Vector3d p;
    for (int c = 0; c < 3; ++c) {
      double v = 0;
      if (!ParseNumber(parts[static_cast<size_t>(c)], v) || !std::isfinite(v))
        throw UsageError("--landmark " + text + ": expected three numbers X,Y,Z after '='");
      p[c] = v;
    }
    return {label, p};
  }
  throw UsageError("--landmark " + text + ": expected " + expected);
}

void PlaceMarkersOptions::Check() const {
  if (landmarks.size() < 4)
    throw UsageError(
        "--landmark: expected at least 4 landmarks (e.g. NOSE_TIP, EYE_OUT_L, "
        "EYE_OUT_R, LCL, LCR, CHIN), found " +
        std::to_string(landmarks.size()));
  CheckOption(max_landmark_offset_mm > 0, "--max-landmark-offset", max_landmark_offset_mm,
              "a distance > 0 mm");
}

namespace {

// The landmarks as points of the head (a vertex's position, or the point given), each checked:
// a marker of the key visemes, a vertex of the mesh, no two on one point.
struct LandmarkPoints {
  std::vector<Eigen::Index> marker;    // index into the markers
  std::vector<Eigen::Vector3d> point;  // mesh coordinates
  std::map<std::string, int> vertex;   // the landmarks given as vertices
};

LandmarkPoints ResolveLandmarks(const FaceMeshGeometry& mesh,
                                const std::vector<std::string>& markers,
                                const std::map<std::string, Landmark>& landmarks,
                                const std::string& source) {
  LandmarkPoints out;
  const Eigen::Index vertices = mesh.rest.rows();
  auto vertex_position = [&](int v) { return Eigen::Vector3d(mesh.rest.row(v).cast<double>()); };
  auto index_of = [&](const std::string& label) -> Eigen::Index {
    const auto it = std::find(markers.begin(), markers.end(), label);
    return it == markers.end() ? -1 : it - markers.begin();
  };
  for (const auto& [label, where] : landmarks) {
    const Eigen::Index k = index_of(label);
    if (k < 0) {
      std::string known;
      for (const auto& m : markers) known += (known.empty() ? "" : ", ") + m;
      throw Error(source + ": landmark " + label + " is not a marker of the key visemes (" + known +
                  ")");
    }
    Eigen::Vector3d point;
    if (const int* v = std::get_if<int>(&where)) {
      if (*v >= vertices)
        throw Error(source + ": landmark " + label + ": vertex " + std::to_string(*v) +
                    " is not in mesh " + mesh.name + " (" + std::to_string(vertices) +
                    " vertices)");
      point = vertex_position(*v);
      out.vertex[label] = *v;
    } else {
      point = std::get<Eigen::Vector3d>(where);
    }
    out.marker.push_back(k);
    out.point.push_back(point);
  }
  // Two landmarks on one point of the head (the same vertex given twice) fix nothing between them.
  for (size_t i = 0; i < out.point.size(); ++i)
    for (size_t j = i + 1; j < out.point.size(); ++j)
      if ((out.point[i] - out.point[j]).norm() <= 1e-9 * (1 + out.point[i].norm()))
        throw Error(source + ": landmarks " + markers[static_cast<size_t>(out.marker[i])] +
                    " and " + markers[static_cast<size_t>(out.marker[j])] +
                    " are the same point of the head: give each marker its own vertex");
  return out;
}

// The similarity (Umeyama, with scale) from the landmarks' markers at rest to the landmarks on
// the head; refused when the landmarks lie on a line, or a position landmark is off the surface.
struct LandmarkSimilarity {
  Eigen::Matrix3d sr;        // rotation times scale
  Eigen::Vector3d st;        // translation
  double scale = 1;          // mesh units per marker mm
  Eigen::MatrixXd src;       // the landmarks' markers at rest, 3 x m (mm)
  Eigen::MatrixXd residual;  // m x 3: landmark minus its similar image (mesh units)
  double rms_mm = 0;         // of the residual, in marker mm
};

LandmarkSimilarity FitSimilarity(const FaceMeshGeometry& mesh,
                                 const std::vector<std::string>& markers,
                                 const Eigen::VectorXd& rest_mm, const LandmarkPoints& lm,
                                 double max_landmark_offset_mm, const std::string& source) {
  LandmarkSimilarity out;
  const auto m = static_cast<Eigen::Index>(lm.marker.size());
  Eigen::MatrixXd& src = out.src;
  src.resize(3, m);
  Eigen::MatrixXd dst(3, m);
  for (Eigen::Index i = 0; i < m; ++i) {
    src.col(i) = rest_mm.segment<3>(3 * lm.marker[static_cast<size_t>(i)]);
    dst.col(i) = lm.point[static_cast<size_t>(i)];
  }
  const Eigen::MatrixXd centred = src.colwise() - src.rowwise().mean();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred);
  if (m < 3 || svd.singularValues()(1) < 1.0)
    throw Error(source +
                ": the landmarks fix no similarity: they lie on one line in the rest "
                "shape (give landmarks spread over the face: nose tip, eye corners, "
                "mouth corners, chin)");
  const Eigen::Matrix4d sim = Eigen::umeyama(src, dst, true);
  out.sr = sim.block<3, 3>(0, 0);
  out.st = sim.block<3, 1>(0, 3);
  out.scale = std::cbrt(out.sr.determinant());
  // Position landmarks lie on the surface, within the tolerance (in marker mm).
  for (size_t i = 0; i < lm.point.size(); ++i) {
    const std::string& label = markers[static_cast<size_t>(lm.marker[i])];
    if (lm.vertex.count(label)) continue;
    const Eigen::Vector3d q = NearestSurfacePoint(mesh, lm.point[i]).first;
    const double off = (q - lm.point[i]).norm() / out.scale;
    if (off > max_landmark_offset_mm)
      throw Error(source + ": landmark " + label + " (" + FormatFixed(lm.point[i].x(), 4) + ", " +
                  FormatFixed(lm.point[i].y(), 4) + ", " + FormatFixed(lm.point[i].z(), 4) +
                  ") is " + Mm(off) + " off the surface of mesh " + mesh.name + " (at most " +
                  Mm(max_landmark_offset_mm) +
                  "): give a point on the head, in the mesh's coordinates, or a vertex index");
  }
  double sq = 0;
  out.residual.resize(m, 3);
  for (Eigen::Index i = 0; i < m; ++i) {
    out.residual.row(i) = (dst.col(i) - (out.sr * src.col(i) + out.st)).transpose();
    sq += out.residual.row(i).squaredNorm();
  }
  out.rms_mm = std::sqrt(sq / static_cast<double>(m)) / out.scale;
  return out;
}

// Which vertices ride the jaw (the lower lip and below): those the mouth's opener moves by a
// quarter of its largest displacement (jawOpen, else the first opener that moves a vertex:
// mouthOpen, viseme_aa, VRM's aa, ...; synth/lip_seal.h: a head exported with an empty jawOpen
// is not a head whose every vertex rides it), and within 8 mm of the lips, the slit itself:
// below the line through the lip pairs' midpoints, whatever the opener does to the upper lip.
// Empty without an opener that moves.
std::vector<bool> JawRiders(const FaceMeshGeometry& mesh) {
  std::vector<bool> vertex_rides;
  const int opener = MovingOpener(mesh);
  if (opener < 0) return vertex_rides;
  const Eigen::VectorXf norms = mesh.deltas[static_cast<size_t>(opener)].rowwise().norm();
  const float top = norms.maxCoeff();
  for (Eigen::Index v = 0; v < mesh.rest.rows(); ++v)
    vertex_rides.push_back(norms(v) >= 0.25f * top);
  const std::optional<LipSeal> seal = FindLipSeal(mesh);
  if (!seal || seal->pairs.size() < 2) return vertex_rides;
  // The slit in the mesh's frontal plane (x lateral, y up), from right to left.
  std::vector<Eigen::Vector2d> slit;
  for (const auto& [upper, lower] : seal->pairs)
    slit.push_back(0.5 * (mesh.rest.row(upper) + mesh.rest.row(lower)).head<2>().cast<double>());
  std::sort(slit.begin(), slit.end(),
            [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x(); });
  const double near = 8.0 / seal->mm_per_unit;
  for (Eigen::Index v = 0; v < mesh.rest.rows(); ++v) {
    const double x = mesh.rest(v, 0), y = mesh.rest(v, 1);
    if (x < slit.front().x() || x > slit.back().x()) continue;
    size_t k = 1;
    while (k + 1 < slit.size() && slit[k].x() < x) ++k;
    const double span = slit[k].x() - slit[k - 1].x();
    const double u = span > 0 ? (x - slit[k - 1].x()) / span : 0.0;
    const double line = slit[k - 1].y() + u * (slit[k].y() - slit[k - 1].y());
    if (std::abs(y - line) < near) vertex_rides[static_cast<size_t>(v)] = y < line;
  }
  return vertex_rides;
}

// Mirror partners: the marker nearest the rest position mirrored across x = 0, within 5 mm
// (-1: none, and for markers within 2 mm of the midline).
std::vector<Eigen::Index> MirrorPartners(const Eigen::VectorXd& rest_mm) {
  const Eigen::Index n = rest_mm.size() / 3;
  std::vector<Eigen::Index> partner(static_cast<size_t>(n), -1);
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Vector3d mirrored = rest_mm.segment<3>(3 * k);
    if (std::abs(mirrored.x()) < 2.0) continue;
    mirrored.x() = -mirrored.x();
    double best = 5.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const double d = (rest_mm.segment<3>(3 * j) - mirrored).norm();
      if (j != k && d < best) {
        best = d;
        partner[static_cast<size_t>(k)] = j;
      }
    }
  }
  return partner;
}

// The warp from the markers' rest shape onto the head: the landmark similarity, then the spline
// through its residuals on the similarity's image of the landmarks.
struct RestToHead {
  LandmarkSimilarity sim;
  Spline spline;

  Eigen::Vector3d Similar(const Eigen::Vector3d& x) const { return sim.sr * x + sim.st; }
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const {
    const Eigen::Vector3d y = Similar(x);
    return y + spline(y);
  }
};

RestToHead FitRestToHead(const FaceMeshGeometry& mesh, const std::vector<std::string>& markers,
                         const Eigen::VectorXd& rest_mm, const LandmarkPoints& lm,
                         double max_landmark_offset_mm, const std::string& source) {
  RestToHead w;
  w.sim = FitSimilarity(mesh, markers, rest_mm, lm, max_landmark_offset_mm, source);
  const auto m = static_cast<Eigen::Index>(lm.marker.size());
  Eigen::MatrixXd mapped(3, m);
  for (Eigen::Index i = 0; i < m; ++i) mapped.col(i) = w.Similar(w.sim.src.col(i));
  w.spline = FitSpline(mapped, w.sim.residual);
  return w;
}

// Gives each marker a vertex of its own: the nearest free vertex of the marker's kind (riding the
// jaw or not, as its surface point's triangle is: the majority of its corners), so that a marker
// on the upper lip never takes the lower lip's vertex beside it.
class VertexAssigner {
 public:
  VertexAssigner(const FaceMeshGeometry& mesh, const std::vector<std::string>& markers,
                 const std::string& source, PlaceMarkersSummary& s, std::vector<char> skin)
      : skin_(std::move(skin)),
        mesh_(mesh),
        markers_(markers),
        source_(source),
        s_(s),
        vertex_rides_(JawRiders(mesh)),
        marker_class_(markers.size(), 0),
        surface_(markers.size()) {}

  Eigen::Vector3d VertexPosition(int v) const {
    return Eigen::Vector3d(mesh_.rest.row(v).cast<double>());
  }

  // Marker k's point on the surface, nearest its warped rest position w; its kind from the
  // triangle's corner nearest that point.
  void SetSurfacePoint(Eigen::Index k, const Eigen::Vector3d& w) {
    PlacedMarker& pm = s_.markers[static_cast<size_t>(k)];
    const auto [point, triangle] = NearestSurfacePoint(mesh_, w);
    surface_[static_cast<size_t>(k)] = point;
    pm.surface_mm = (point - w).norm() / s_.scale;
    if (!vertex_rides_.empty()) {
      int corner = mesh_.triangles[triangle][0];
      for (int c = 1; c < 3; ++c)
        if ((VertexPosition(mesh_.triangles[triangle][c]) - point).norm() <
            (VertexPosition(corner) - point).norm())
          corner = mesh_.triangles[triangle][c];
      marker_class_[static_cast<size_t>(k)] = vertex_rides_[static_cast<size_t>(corner)] ? 1 : -1;
    }
    pm.rides_jaw = marker_class_[static_cast<size_t>(k)] == 1;
  }
  const Eigen::Vector3d& SurfacePoint(Eigen::Index k) const {
    return surface_[static_cast<size_t>(k)];
  }
  // A mirrored marker is of its partner's kind.
  void CopyKind(Eigen::Index k, Eigen::Index partner) {
    marker_class_[static_cast<size_t>(k)] = marker_class_[static_cast<size_t>(partner)];
    s_.markers[static_cast<size_t>(k)].rides_jaw = marker_class_[static_cast<size_t>(k)] == 1;
  }

  // The free vertex of marker k's kind nearest p; any free vertex when none of its kind is left
  // (a coarse head).
  int Nearest(Eigen::Index k, const Eigen::Vector3d& p) {
    const int kind = marker_class_[static_cast<size_t>(k)];
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < mesh_.rest.rows(); ++v) {
      if (taken_.count(static_cast<int>(v)) || !Allowed(kind, v)) continue;
      const double d = (VertexPosition(static_cast<int>(v)) - p).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(v);
      }
    }
    if (best < 0 && kind != 0) {
      marker_class_[static_cast<size_t>(k)] = 0;
      const int any = Nearest(k, p);
      marker_class_[static_cast<size_t>(k)] = kind;
      return any;
    }
    if (best < 0)
      throw Error(source_ + ": mesh " + mesh_.name + " has no free vertex left for marker " +
                  markers_[static_cast<size_t>(k)] + " (" + std::to_string(mesh_.rest.rows()) +
                  " vertices for " + std::to_string(markers_.size()) + " markers)");
    return best;
  }

  void Take(Eigen::Index k, int v) {
    PlacedMarker& pm = s_.markers[static_cast<size_t>(k)];
    pm.vertex = v;
    if (static_cast<size_t>(v) < mesh_.vertex_primitive.size()) {
      pm.primitive = mesh_.vertex_primitive[static_cast<size_t>(v)];
      pm.material = mesh_.primitive_materials[static_cast<size_t>(pm.primitive)];
    }
    pm.vertex_mm = (VertexPosition(v) - surface_[static_cast<size_t>(k)]).norm() / s_.scale;
    taken_.insert(v);
    s_.map.vertices[pm.label] = v;
  }

 private:
  bool Allowed(int kind, Eigen::Index v) const {
    if (!skin_.empty() && !skin_[static_cast<size_t>(v)]) return false;
    return kind == 0 || (kind == 1) == vertex_rides_[static_cast<size_t>(v)];
  }

  const std::vector<char> skin_;  // per vertex: on the skin (empty: every vertex)

  const FaceMeshGeometry& mesh_;
  const std::vector<std::string>& markers_;
  const std::string& source_;
  PlaceMarkersSummary& s_;
  const std::vector<bool> vertex_rides_;  // empty without a jawOpen target
  std::vector<int> marker_class_;         // 1 rides the jaw, -1 still, 0 either
  std::vector<Eigen::Vector3d> surface_;
  std::set<int> taken_;
};

}  // namespace

PlaceMarkersSummary PlaceMarkers(const FaceMeshGeometry& mesh,
                                 const std::vector<std::string>& markers,
                                 const Eigen::VectorXd& rest_mm,
                                 const std::map<std::string, Landmark>& landmarks,
                                 double max_landmark_offset_mm, const std::string& source) {
  const auto n = static_cast<Eigen::Index>(markers.size());
  if (rest_mm.size() != 3 * n) throw Error(source + ": the rest shape needs 3 values per marker");
  PlaceMarkersSummary s;
  s.mesh = mesh.name;
  s.map.mesh = mesh.name;
  if (mesh.triangles.empty())
    throw Error(source + ": mesh " + mesh.name +
                " has no triangles: markers are placed on a surface (give a triangle mesh)");
  const LandmarkPoints lm = ResolveLandmarks(mesh, markers, landmarks, source);
  // 1. The similarity from the markers' rest positions to the landmarks, 2. the spline.
  const RestToHead warp = FitRestToHead(mesh, markers, rest_mm, lm, max_landmark_offset_mm, source);
  s.scale = warp.sim.scale;
  s.similarity_rms_mm = warp.sim.rms_mm;
  const std::vector<Eigen::Index> partner = MirrorPartners(rest_mm);
  // The head's mid-sagittal plane: the image of the rest shape's x = 0 plane.
  const Eigen::Vector3d plane_normal = (warp.sim.sr * Eigen::Vector3d::UnitX()).normalized();
  const Eigen::Vector3d plane_point = warp(Eigen::Vector3d::Zero());
  auto mirror = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return p - 2 * (p - plane_point).dot(plane_normal) * plane_normal;
  };
  // 3. Surface points, then vertices: landmarks first, the left side and the midline, then the
  // right side as mirrors of their partners.
  s.markers.resize(static_cast<size_t>(n));
  // The skin: the primitive most landmarks lie on, and any other that holds two of them; the
  // markers' surface points and vertices are on it alone (never an eye, the lashes, the teeth or
  // the mouth's inside, whatever their meshes are called).
  std::vector<char> skin;
  FaceMeshGeometry on_skin = mesh;
  if (mesh.vertex_primitive.size() == static_cast<size_t>(mesh.rest.rows()) &&
      mesh.primitive_materials.size() > 1) {
    std::vector<int> held(mesh.primitive_materials.size(), 0), of_landmark;
    for (size_t i = 0; i < lm.point.size(); ++i) {
      // A vertex landmark is on its vertex's primitive; a position on its nearest triangle's.
      const auto given = lm.vertex.find(markers[static_cast<size_t>(lm.marker[i])]);
      const int v = given != lm.vertex.end()
                        ? given->second
                        : mesh.triangles[NearestSurfacePoint(mesh, lm.point[i]).second][0];
      const int p = mesh.vertex_primitive[static_cast<size_t>(v)];
      of_landmark.push_back(p);
      ++held[static_cast<size_t>(p)];
    }
    const int most = static_cast<int>(std::max_element(held.begin(), held.end()) - held.begin());
    for (size_t p = 0; p < held.size(); ++p)
      if (static_cast<int>(p) == most || held[p] >= 2)
        s.skin_primitives.push_back(static_cast<int>(p));
    auto is_skin = [&](int p) {
      return std::find(s.skin_primitives.begin(), s.skin_primitives.end(), p) !=
             s.skin_primitives.end();
    };
    for (size_t i = 0; i < lm.point.size(); ++i)
      if (!is_skin(of_landmark[i]))
        s.off_skin.push_back(markers[static_cast<size_t>(lm.marker[i])] + " on primitive " +
                             std::to_string(of_landmark[i]) + " (material " +
                             mesh.primitive_materials[static_cast<size_t>(of_landmark[i])] + ")");
    skin.resize(static_cast<size_t>(mesh.rest.rows()));
    for (size_t v = 0; v < skin.size(); ++v) skin[v] = is_skin(mesh.vertex_primitive[v]);
    std::erase_if(on_skin.triangles, [&](const Eigen::Vector3i& t) {
      return !skin[static_cast<size_t>(t[0])] || !skin[static_cast<size_t>(t[1])] ||
             !skin[static_cast<size_t>(t[2])];
    });
  }
  VertexAssigner assign(on_skin, markers, source, s, skin);
  for (Eigen::Index k = 0; k < n; ++k) {
    PlacedMarker& pm = s.markers[static_cast<size_t>(k)];
    pm.label = markers[static_cast<size_t>(k)];
    assign.SetSurfacePoint(k, warp(rest_mm.segment<3>(3 * k)));
    pm.landmark = landmarks.count(pm.label) > 0;
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    const std::string& label = markers[static_cast<size_t>(k)];
    if (lm.vertex.count(label)) assign.Take(k, lm.vertex.at(label));
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    const std::string& label = markers[static_cast<size_t>(k)];
    if (lm.vertex.count(label)) continue;
    if (landmarks.count(label)) {
      assign.Take(k, assign.Nearest(k, std::get<Eigen::Vector3d>(landmarks.at(label))));
      continue;
    }
    const bool right = rest_mm(3 * k) < 0 && partner[static_cast<size_t>(k)] >= 0;
    if (!right) assign.Take(k, assign.Nearest(k, assign.SurfacePoint(k)));
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    if (s.markers[static_cast<size_t>(k)].vertex >= 0) continue;
    const Eigen::Index j = partner[static_cast<size_t>(k)];
    const int left = s.markers[static_cast<size_t>(j)].vertex;
    assign.CopyKind(k, j);
    assign.Take(k, assign.Nearest(k, mirror(assign.VertexPosition(left))));
    s.markers[static_cast<size_t>(k)].mirror_of = markers[static_cast<size_t>(j)];
  }
  return s;
}

std::string PlaceMarkersSummary::Table() const {
  std::string table = "marker        vertex  to surface  to vertex\n";
  double worst = 0;
  for (const auto& m : markers) {
    std::string label = m.label;
    label.resize(std::max<size_t>(label.size(), 12), ' ');
    std::string note = m.landmark ? "  landmark" : "";
    if (!m.mirror_of.empty()) note += "  mirrors " + m.mirror_of;
    if (m.rides_jaw) note += "  rides the jaw";
    if (m.primitive >= 0 && !skin_primitives.empty())
      note += "  primitive " + std::to_string(m.primitive) +
              (m.material.empty() ? "" : " (" + m.material + ")");
    table += label + "  " + std::to_string(m.vertex) + "  " + FormatFixed(m.surface_mm, 1) +
             " mm  " + FormatFixed(m.vertex_mm, 1) + " mm" + note + "\n";
    worst = std::max(worst, m.surface_mm);
  }
  return table + std::to_string(markers.size()) + " markers on mesh " + mesh +
         ": landmarks fit by the similarity to " + FormatFixed(similarity_rms_mm, 1) +
         " mm RMS, the farthest marker " + FormatFixed(worst, 1) + " mm from the surface";
}

std::vector<std::string> PlaceMarkersSummary::Warnings() const {
  std::vector<std::string> out;
  for (const auto& off : off_skin)
    out.push_back("landmark " + off +
                  " lies off the skin the other landmarks are on (an eye, the teeth, the mouth's "
                  "inside?); the markers were placed on the skin (--strict refuses this)");
  if (!still_targets.empty()) {
    std::string list;
    for (const auto& t : still_targets) list += (list.empty() ? "" : ", ") + t;
    out.push_back(std::to_string(still_targets.size()) +
                  " of the head's targets move no vertex and are left out: " + list);
  }
  return out;
}

PlaceMarkersSummary RunPlaceMarkers(const PlaceMarkersOptions& o) {
  o.Check();
  if (std::filesystem::exists(o.out))
    throw Error(o.out.string() + ": exists (nothing is overwritten)");
  const FaceModel face = FaceModel::Load(o.face);
  std::string mesh = o.mesh;
  if (mesh.empty()) {
    Eigen::Index most = -1;
    for (const auto& name : face.morph_meshes()) {
      const auto rows = face.Geometry(name).rest.rows();
      if (rows > most) {
        most = rows;
        mesh = name;
      }
    }
  }
  const auto meshes = face.morph_meshes();
  if (std::find(meshes.begin(), meshes.end(), mesh) == meshes.end()) {
    std::string known;
    for (const auto& name : meshes) known += (known.empty() ? "" : ", ") + name;
    throw Error(o.face.string() + ": --mesh " + mesh + " is not a mesh with morph targets (" +
                known + ")");
  }
  const FaceMeshGeometry g = face.Geometry(mesh);
  const learn::KeyVisemes keys = learn::KeyVisemes::Read(o.visemes);
  // The rest shape synthesis fits the face to (synth/stage.cc).
  const auto sil = keys.visemes.find("sil");
  const Eigen::VectorXd rest =
      sil != keys.visemes.end() ? sil->second.mean_mm : keys.neutral_mean_mm;
  PlaceMarkersSummary s =
      PlaceMarkers(g, keys.markers, rest, o.landmarks, o.max_landmark_offset_mm, o.face.string());
  if (o.strict && !s.off_skin.empty())
    throw Error(o.face.string() + ": --strict: landmark " + s.off_skin.front() +
                " lies off the skin the others are on (an eye, the teeth, the mouth's inside?): "
                "give a point of the face's skin; nothing was written");
  // The targets synthesis fits: on a VRM head its expressions (what VRM runtimes drive); with
  // jawOpen (an ARKit set) its own targets but the Oculus viseme_* ones; else every target (the
  // file names none).
  s.map.targets = o.targets;
  const auto own_end = g.target_names.begin() + static_cast<std::ptrdiff_t>(g.own_targets);
  if (s.map.targets.empty() && own_end != g.target_names.end()) {
    s.map.targets.assign(own_end, g.target_names.end());
  } else if (s.map.targets.empty() &&
             std::find(g.target_names.begin(), own_end, "jawOpen") != own_end) {
    for (auto t = g.target_names.begin(); t != own_end; ++t)
      if (t->rfind("viseme_", 0) != 0) s.map.targets.push_back(*t);
  }
  for (const auto& t : s.map.targets)
    if (std::find(g.target_names.begin(), g.target_names.end(), t) == g.target_names.end())
      throw Error(o.face.string() + ": --targets " + t + " is not a morph target of mesh " + mesh);
  // Never a target that moves nothing; by default no whole-face preset or hide shape either.
  s.still_targets = face.StillTargets();
  const bool every = s.map.targets.empty();  // the file then names none: all of the mesh's own
  if (every) s.map.targets.assign(g.target_names.begin(), own_end);
  std::erase_if(s.map.targets, [&](const std::string& t) {
    return std::find(s.still_targets.begin(), s.still_targets.end(), t) != s.still_targets.end() ||
           (o.targets.empty() && IsWholeFacePreset(t));
  });
  if (every && s.map.targets.size() == g.own_targets) s.map.targets.clear();
  nlohmann::json placed = nlohmann::json::object();
  for (const auto& pm : s.markers) {
    nlohmann::json e = {{"vertex", pm.vertex},
                        {"surface_mm", std::round(pm.surface_mm * 100) / 100},
                        {"vertex_mm", std::round(pm.vertex_mm * 100) / 100}};
    if (pm.landmark) e["landmark"] = true;
    if (pm.rides_jaw) e["rides_jaw"] = true;
    if (!pm.mirror_of.empty()) e["mirror_of"] = pm.mirror_of;
    if (pm.primitive >= 0) e["primitive"] = pm.primitive, e["material"] = pm.material;
    placed[pm.label] = e;
  }
  nlohmann::json vertices = nlohmann::json::object();
  for (const auto& [label, v] : s.map.vertices) vertices[label] = v;
  nlohmann::json j = {
      {"format", "facemo-marker-vertices"},
      {"version", 1},
      {"face", o.face.filename().string()},
      {"mesh", mesh},
      {"vertices", vertices},
      {"note", "Placed by facemo-face place from " + std::to_string(o.landmarks.size()) +
                   " landmarks and the rest shape of " + o.visemes.filename().string() +
                   " (docs/formats/marker-vertices.md, \"Making one\")."},
      {"placement",
       {{"similarity_rms_mm", std::round(s.similarity_rms_mm * 100) / 100}, {"markers", placed}}}};
  if (!s.map.targets.empty()) j["targets"] = s.map.targets;
  WriteJsonFile(o.out, j);
  return s;
}

}  // namespace facemo::synth
