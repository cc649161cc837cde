#include "synth/lip_seal.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "core/error.h"
#include "core/nnls.h"
#include "core/numbers.h"
#include "core/phonesets.h"
#include "synth/frames.h"

namespace facemo::synth {

namespace {

struct Candidate {
  int upper, lower;
  double separation, rest;
};

// Area-weighted vertex normals (glTF's counter-clockwise front faces).
Eigen::MatrixX3d VertexNormals(const Eigen::MatrixX3d& p,
                               const std::vector<Eigen::Vector3i>& tris) {
  Eigen::MatrixX3d n = Eigen::MatrixX3d::Zero(p.rows(), 3);
  for (const auto& t : tris) {
    if ((t.array() < 0).any() || (t.array() >= p.rows()).any()) continue;
    const Eigen::Vector3d a = p.row(t[0]), b = p.row(t[1]), c = p.row(t[2]);
    const Eigen::RowVector3d fn = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) n.row(t[k]) += fn;
  }
  return n;
}

}  // namespace

namespace {

// The lips as the target `opener` parts them.
std::optional<LipSeal> FindWith(const FaceMeshGeometry& g, int opener, std::string* why) {
  auto fail = [&](const std::string& reason) -> std::optional<LipSeal> {
    if (why) *why = "mesh " + g.name + ": " + reason;
    return std::nullopt;
  };
  // World coordinates (glTF metres, the node's rotation and scale) in mm.
  const Eigen::Matrix3d lin = g.world_from_mesh.topLeftCorner<3, 3>();
  const Eigen::Index n = g.rest.rows();
  const Eigen::MatrixX3d rest = 1000.0 * g.rest.cast<double>() * lin.transpose();
  auto world = [&](const Eigen::MatrixX3f& d) -> Eigen::MatrixX3d {
    if (d.rows() != n) return Eigen::MatrixX3d::Zero(n, 3);
    return 1000.0 * d.cast<double>() * lin.transpose();
  };
  const Eigen::MatrixX3d open = world(g.deltas[static_cast<size_t>(opener)]);
  const Eigen::VectorXd moved = open.rowwise().norm();
  const double most = n > 0 ? moved.maxCoeff() : 0.0;
  if (!(most > 0.1)) return fail(g.target_names[static_cast<size_t>(opener)] + " moves no vertex");

  std::vector<Candidate> found;
  double radius_used = 0;
  for (const double radius : {2.0, 4.0, 8.0}) {
    // A grid of cells `radius` wide over the rest vertices.
    std::unordered_map<int64_t, std::vector<int>> grid;
    auto cell = [&](const Eigen::RowVector3d& p, int dx, int dy, int dz) {
      const auto c = [&](double v, int d) {
        return static_cast<int64_t>(std::floor(v / radius)) + d;
      };
      return ((c(p.x(), dx) & 0x1fffff) << 42) | ((c(p.y(), dy) & 0x1fffff) << 21) |
             (c(p.z(), dz) & 0x1fffff);
    };
    for (Eigen::Index i = 0; i < n; ++i)
      grid[cell(rest.row(i), 0, 0, 0)].push_back(static_cast<int>(i));
    found.clear();
    for (Eigen::Index i = 0; i < n; ++i) {
      if (moved(i) < most / 3) continue;  // the lower lip moves with the opener
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = grid.find(cell(rest.row(i), dx, dy, dz));
            if (it == grid.end()) continue;
            for (const int j : it->second) {
              if (j == i || moved(j) >= moved(i)) continue;  // j: the one that moves less
              const double d0 = (rest.row(i) - rest.row(j)).norm();
              if (d0 > radius) continue;
              const double d1 = (rest.row(i) + open.row(i) - rest.row(j) - open.row(j)).norm();
              const double separation = d1 - d0;
              if (separation < most / 3 || separation < 3.0 * d0) continue;
              found.push_back({j, static_cast<int>(i), separation, d0});
            }
          }
    }
    if (!found.empty()) {
      radius_used = radius;
      break;
    }
  }
  if (found.empty())
    return fail(g.target_names[static_cast<size_t>(opener)] +
                " parts no two vertices that lie within 8 mm at rest: no lips found");
  // Each vertex in one pair only: the nearest at rest first.
  std::sort(found.begin(), found.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.rest, b.separation, a.upper, a.lower) <
           std::tie(b.rest, a.separation, b.upper, b.lower);
  });
  std::vector<char> used(static_cast<size_t>(n), 0);
  std::vector<Candidate> pairs;
  for (const auto& c : found) {
    if (used[static_cast<size_t>(c.upper)] || used[static_cast<size_t>(c.lower)]) continue;
    used[static_cast<size_t>(c.upper)] = used[static_cast<size_t>(c.lower)] = 1;
    pairs.push_back(c);
  }
  // Forward: where the skin the opener moves faces (its normals' sum, off the vertical).
  const Eigen::MatrixX3d normals = VertexNormals(rest, g.triangles);
  Eigen::Vector3d facing = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i)
    if (moved(i) >= most / 3) facing += normals.row(i).transpose();
  facing.y() = 0;
  const Eigen::Vector3d forward =
      facing.norm() > 0 ? Eigen::Vector3d(facing.normalized()) : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d lateral = Eigen::Vector3d::UnitY().cross(forward).normalized();
  auto mid = [&](const Candidate& c) {
    return Eigen::Vector3d(0.5 * (rest.row(c.upper) + rest.row(c.lower)).transpose());
  };
  double lo = 1e300, hi = -1e300;
  for (const auto& c : pairs) {
    const double x = lateral.dot(mid(c));
    lo = std::min(lo, x), hi = std::max(hi, x);
  }
  const double centre = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  std::vector<Candidate> middle;
  double front = -1e300;
  for (const auto& c : pairs) {
    if (std::abs(lateral.dot(mid(c)) - centre) > 0.5 * half + 0.5) continue;  // to 0.5 mm
    middle.push_back(c);
    front = std::max(front, forward.dot(mid(c)));
  }
  std::vector<Candidate> lips;
  for (const auto& c : middle)
    if (forward.dot(mid(c)) >= front - std::max(6.0, radius_used)) lips.push_back(c);
  std::sort(lips.begin(), lips.end(), [&](const Candidate& a, const Candidate& b) {
    return lateral.dot(mid(a)) < lateral.dot(mid(b));  // the head's right to its left
  });

  LipSeal s;
  s.mesh = g.name;
  s.opener = g.target_names[static_cast<size_t>(opener)];
  s.mm_per_unit = 1000.0 * std::cbrt(std::abs(lin.determinant()));
  s.target_names = g.target_names;
  const auto k = static_cast<Eigen::Index>(lips.size());
  s.rest_mm.resize(3 * k);
  s.rest_gap_mm.resize(k);
  s.deltas_mm = Eigen::MatrixXd::Zero(3 * k, static_cast<Eigen::Index>(g.target_names.size()));
  std::vector<Eigen::MatrixX3d> deltas;
  for (const auto& d : g.deltas) deltas.push_back(world(d));
  for (Eigen::Index p = 0; p < k; ++p) {
    const Candidate& c = lips[static_cast<size_t>(p)];
    s.pairs.emplace_back(c.upper, c.lower);
    s.rest_mm.segment<3>(3 * p) = (rest.row(c.upper) - rest.row(c.lower)).transpose();
    s.rest_gap_mm(p) = s.rest_mm.segment<3>(3 * p).norm();
    for (size_t t = 0; t < deltas.size(); ++t)
      s.deltas_mm.block<3, 1>(3 * p, static_cast<Eigen::Index>(t)) =
          (deltas[t].row(c.upper) - deltas[t].row(c.lower)).transpose();
  }
  s.rest_closed = s.rest_gap_mm.maxCoeff() <= 1.5;
  s.tolerance_mm = s.rest_closed ? Eigen::VectorXd((s.rest_gap_mm.array() + 0.2).cwiseMax(1.0))
                                 : Eigen::VectorXd::Constant(k, 1.0);
  return s;
}

}  // namespace

const std::vector<std::string>& MouthOpeners() {
  static const std::vector<std::string> names = {"jawOpen",  "mouthOpen", "viseme_aa", "aa",
                                                 "vrc.v_aa", "Fcl_MTH_A", "MTH_A",     "A"};
  return names;
}

int MovingOpener(const FaceMeshGeometry& g) {
  for (const auto& name : MouthOpeners()) {
    const auto it = std::find(g.target_names.begin(), g.target_names.end(), name);
    if (it == g.target_names.end()) continue;
    const auto t = static_cast<size_t>(it - g.target_names.begin());
    if (g.deltas[t].size() > 0 && g.deltas[t].cwiseAbs().maxCoeff() > 0) return static_cast<int>(t);
  }
  return -1;
}

std::optional<LipSeal> FindLipSeal(const FaceMeshGeometry& g, std::string* why) {
  bool any = false;
  for (const auto& name : MouthOpeners()) {
    const auto it = std::find(g.target_names.begin(), g.target_names.end(), name);
    if (it == g.target_names.end()) continue;
    any = true;
    if (auto s = FindWith(g, static_cast<int>(it - g.target_names.begin()), why)) return s;
  }
  if (!any && why)
    *why = "mesh " + g.name +
           ": no shape opens the mouth (jawOpen, mouthOpen, viseme_aa or aa), so its lips cannot "
           "be found";
  return std::nullopt;
}

std::optional<LipSeal> FindLipSeal(const FaceModel& face, const std::string& mesh,
                                   std::string* why) {
  std::string chosen = mesh;
  if (chosen.empty()) {
    Eigen::Index most = -1;
    for (const auto& m : face.morph_meshes()) {
      const FaceMeshGeometry g = face.Geometry(m);
      if (g.rest.rows() > most) most = g.rest.rows(), chosen = m;
    }
  }
  if (chosen.empty()) {
    if (why) *why = face.path().string() + ": no mesh with morph targets";
    return std::nullopt;
  }
  std::optional<LipSeal> s = FindLipSeal(face.Geometry(chosen), why);
  if (!s && why) *why = face.path().string() + ", " + *why;
  return s;
}

Eigen::MatrixXd LipSeal::Gaps(const std::vector<std::string>& names,
                              const Eigen::MatrixXd& weights) const {
  const auto k = static_cast<Eigen::Index>(pairs.size());
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(3 * k, static_cast<Eigen::Index>(names.size()));
  for (size_t i = 0; i < names.size(); ++i) {
    const auto it = std::find(target_names.begin(), target_names.end(), names[i]);
    if (it != target_names.end())
      d.col(static_cast<Eigen::Index>(i)) = deltas_mm.col(it - target_names.begin());
  }
  const Eigen::MatrixXd v = (d * weights).colwise() + rest_mm;
  Eigen::MatrixXd gaps(k, weights.cols());
  for (Eigen::Index p = 0; p < k; ++p)
    for (Eigen::Index f = 0; f < weights.cols(); ++f) gaps(p, f) = v.block<3, 1>(3 * p, f).norm();
  return gaps;
}

bool LipSeal::Sealed(const Eigen::Ref<const Eigen::VectorXd>& gaps) const {
  return (gaps.array() <= tolerance_mm.array() + 1e-9).all();
}

FitContacts LipSeal::Contacts(const std::vector<std::string>& targets,
                              std::vector<Eigen::Index> frames) const {
  FitContacts c;
  const auto k = static_cast<Eigen::Index>(pairs.size());
  c.rows_mm = Eigen::MatrixXd::Zero(3 * k, static_cast<Eigen::Index>(targets.size()));
  for (size_t i = 0; i < targets.size(); ++i) {
    const auto it = std::find(target_names.begin(), target_names.end(), targets[i]);
    if (it != target_names.end())
      c.rows_mm.col(static_cast<Eigen::Index>(i)) = deltas_mm.col(it - target_names.begin());
  }
  // A closed rest pose is kept as modelled; lips that rest apart are brought to touch.
  c.target_mm =
      rest_closed ? Eigen::VectorXd(Eigen::VectorXd::Zero(3 * k)) : Eigen::VectorXd(-rest_mm);
  c.frames = std::move(frames);
  return c;
}

bool LipSeal::Closable(const std::vector<std::string>& names) const {
  if (rest_closed) return true;
  const FitContacts c = Contacts(names, {});
  const Eigen::Index t = c.rows_mm.cols();
  if (t == 0) return false;
  Eigen::MatrixXd h = c.rows_mm.transpose() * c.rows_mm;
  h.diagonal().array() += 1e-9 * (1 + h.diagonal().maxCoeff());
  const Eigen::VectorXd best =
      BoundedLeastSquares(h, c.rows_mm.transpose() * c.target_mm, Eigen::VectorXd::Zero(t),
                          Eigen::VectorXd::Ones(t), Eigen::VectorXd::Zero(t));
  Eigen::MatrixXd w(t, 1);
  w.col(0) = best;
  return Sealed(Gaps(names, w).col(0));
}

std::string LipSeal::Describe() const {
  std::ostringstream o;
  o << pairs.size() << " lip pairs on mesh " << mesh << " (found by " << opener << "), rest gap "
    << FormatFixed(rest_gap_mm.minCoeff(), 1) << "-" << FormatFixed(rest_gap_mm.maxCoeff(), 1)
    << " mm (" << (rest_closed ? "the lips rest closed" : "the lips rest apart") << ")";
  return o.str();
}

std::vector<std::pair<double, double>> BilabialSpans(const std::vector<TimedLabel>& phones) {
  std::vector<std::pair<double, double>> out;
  for (const auto& p : phones) {
    std::string a;
    for (const PhoneSet set : {PhoneSet::kArpabet, PhoneSet::kFestivalRadio, PhoneSet::kTimit}) {
      a = ToArpabet(set, p.label).value_or("");
      if (!a.empty()) break;
    }
    if ((a == "P" || a == "B" || a == "M") && p.end_s > p.start_s)
      out.emplace_back(p.start_s, p.end_s);
  }
  return out;
}

std::vector<Eigen::Index> SealFrames(const std::vector<std::pair<double, double>>& spans,
                                     double rate_hz, Eigen::Index frames) {
  std::vector<Eigen::Index> out;
  for (const auto& [a, b] : spans) {
    const double third = (b - a) / 3;
    const auto first = static_cast<Eigen::Index>(std::ceil((a + third) * rate_hz));
    const auto last = static_cast<Eigen::Index>(std::floor((b - third) * rate_hz));
    const auto middle = static_cast<Eigen::Index>(std::lround(0.5 * (a + b) * rate_hz));
    for (Eigen::Index f = std::min(first, middle); f <= std::max(last, middle); ++f)
      if (f >= 0 && f < frames) out.push_back(f);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

SealCount CountSealed(const LipSeal& seal, const std::vector<std::pair<double, double>>& spans,
                      const std::vector<std::string>& names, const Eigen::MatrixXd& weights,
                      double rate_hz) {
  SealCount c;
  if (weights.cols() == 0) return c;
  for (const auto& [a, b] : spans) {
    const double t = 0.5 * (a + b);
    const Eigen::Index f =
        std::clamp<Eigen::Index>(std::lround(t * rate_hz), 0, weights.cols() - 1);
    const Eigen::VectorXd gaps = seal.Gaps(names, weights.col(f)).col(0);
    ++c.bilabials;
    if (seal.Sealed(gaps)) {
      ++c.sealed;
    } else if (gaps.maxCoeff() > c.widest_mm) {
      c.widest_mm = gaps.maxCoeff();
      c.widest_at_s = t;
    }
  }
  return c;
}

void InspectLipsOptions::Check() const {
  if (face.empty()) throw UsageError("--face: expected the head (.glb or .gltf)");
  if (!weights.empty() && phones.empty())
    throw UsageError("--weights needs --phones (the bilabials are taken from the phones)");
  if (weights.empty() && !phones.empty())
    throw UsageError("--phones needs --weights (the synthesis whose bilabials to measure)");
}

std::string InspectLipsSummary::Table() const {
  std::string t = "upper\tlower\trest_gap_mm\n";
  for (size_t p = 0; p < seal.pairs.size(); ++p)
    t += std::to_string(seal.pairs[p].first) + "\t" + std::to_string(seal.pairs[p].second) + "\t" +
         FormatFixed(seal.rest_gap_mm(static_cast<Eigen::Index>(p)), 2) + "\n";
  for (const auto& b : bilabials)
    t += b.phone + "\t" + FormatFixed(b.time_s, 3) + " s\t" + FormatFixed(b.widest_mm, 2) +
         " mm\t" + (b.sealed ? "sealed" : "APART") + "\n";
  return t;
}

std::string InspectLipsSummary::Describe() const {
  if (bilabials.empty()) return seal.Describe();
  const auto sealed = std::count_if(bilabials.begin(), bilabials.end(),
                                    [](const BilabialSeal& b) { return b.sealed; });
  return seal.Describe() + "; " + std::to_string(sealed) + " of " +
         std::to_string(bilabials.size()) + " bilabials sealed";
}

InspectLipsSummary RunInspectLips(const InspectLipsOptions& o) {
  o.Check();
  const FaceModel face = FaceModel::Load(o.face);
  std::string why;
  std::optional<LipSeal> seal = FindLipSeal(face, o.mesh, &why);
  if (!seal) throw Error(why);
  InspectLipsSummary s{*seal, {}};
  if (o.weights.empty()) return s;
  const WeightCurves w = ReadWeightsCsv(o.weights);
  for (const auto& p : ReadPhones(o.phones)) {
    if (BilabialSpans({p}).empty()) continue;
    BilabialSeal b;
    b.phone = p.label;
    b.time_s = 0.5 * (p.start_s + p.end_s);
    const Eigen::MatrixXd at = w.At(b.time_s);
    const Eigen::VectorXd gaps = seal->Gaps(w.names, at).col(0);
    b.widest_mm = gaps.maxCoeff();
    b.sealed = seal->Sealed(gaps);
    s.bilabials.push_back(b);
  }
  return s;
}

}  // namespace facemo::synth
