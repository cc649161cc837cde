#include "synth/obj_head.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/face_model.h"
#include "core/numbers.h"

namespace facemo::synth {
namespace fs = std::filesystem;

namespace {

constexpr uintmax_t kMaxObjBytes = uintmax_t{1} << 31;  // 2 GiB: far past any head

// A corner "v", "v/vt", "v//vn" or "v/vt/vn" as a 0-based vertex index of `count` read so far.
bool CornerIndex(std::string_view corner, Eigen::Index count, Eigen::Index* index) {
  const std::string_view v = corner.substr(0, corner.find('/'));
  int64_t i = 0;
  if (!ParseInteger(v, i) || i == 0) return false;
  const int64_t at = i > 0 ? i - 1 : count + i;  // negative: relative to the end
  if (at < 0 || at >= count) return false;
  *index = static_cast<Eigen::Index>(at);
  return true;
}

}  // namespace

ObjMesh ReadObj(const fs::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(file + ": no such file");
  const uintmax_t size = fs::file_size(path, ec);
  if (ec || size > kMaxObjBytes)
    throw Error(file + ": cannot read the OBJ" + (ec ? ": " + ec.message() : " (over 2 GiB)"));
  std::ifstream in(path, std::ios::binary);
  ObjMesh mesh;
  std::vector<float> xyz;
  std::string line;
  int64_t number = 0;
  auto fail = [&](const std::string& expected, const std::string& found) {
    ThrowFieldError(file, "line " + std::to_string(number), expected, "'" + found + "'");
  };
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string kind;
    if (!(words >> kind) || kind[0] == '#') continue;
    if (kind == "o" && mesh.name.empty()) {
      std::getline(words >> std::ws, mesh.name);
    } else if (kind == "v") {
      double p[3];
      std::string w;
      for (double& c : p) {
        if (!(words >> w) || !ParseNumber(w, c) || !std::isfinite(c))
          fail("a vertex of three finite numbers", line);
      }
      for (double c : p) xyz.push_back(static_cast<float>(c));
    } else if (kind == "f") {
      const auto count = static_cast<Eigen::Index>(xyz.size() / 3);
      std::vector<Eigen::Index> corners;
      std::string w;
      while (words >> w) {
        Eigen::Index i = 0;
        if (!CornerIndex(w, count, &i))
          fail("face corners that are vertices defined above (1 to " + std::to_string(count) + ")",
               line);
        corners.push_back(i);
      }
      if (corners.size() < 3) fail("a face of at least three corners", line);
      for (size_t k = 1; k + 1 < corners.size(); ++k)
        mesh.triangles.emplace_back(static_cast<int>(corners[0]), static_cast<int>(corners[k]),
                                    static_cast<int>(corners[k + 1]));
    }
    // vn, vt, g, s, usemtl, mtllib: nothing facemo needs from them.
  }
  if (xyz.empty()) ThrowFieldError(file, "v", "at least one vertex", "none");
  if (mesh.name.empty()) mesh.name = path.stem().string();
  mesh.vertices = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
  return mesh;
}

void ImportObjOptions::Check() const {
  if (neutral.empty()) throw UsageError("--neutral: expected the rest shape's OBJ");
  if (shapes.empty()) throw UsageError("--shapes: expected shape OBJs or a folder of them");
  if (out.empty()) throw UsageError("-o: expected the .glb to write");
  if (!(scale > 0) || !std::isfinite(scale))
    throw UsageError("--scale: expected OBJ units per metre > 0, found " + std::to_string(scale));
  std::error_code ec;
  if (fs::exists(out, ec))
    throw UsageError("-o " + out.string() + ": exists (facemo-face import does not overwrite)");
}

std::string ImportObjSummary::Describe() const {
  return std::to_string(vertices) + " vertices, " + std::to_string(triangles) + " triangles, " +
         std::to_string(targets.size()) + " morph targets" +
         (still.empty() ? std::string()
                        : "; " + std::to_string(still.size()) +
                              " identical to the neutral (they move no vertex)");
}

ImportObjSummary RunImportObj(const ImportObjOptions& o) {
  o.Check();
  const ObjMesh rest = ReadObj(o.neutral);
  if (rest.triangles.empty()) ThrowFieldError(o.neutral.string(), "f", "triangles", "none");
  // The shapes: files as given, folders expanded (sorted), the neutral left out.
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& s : o.shapes) {
    if (fs::is_directory(s, ec)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(s))
        if (e.path().extension() == ".obj" && !fs::equivalent(e.path(), o.neutral, ec))
          found.push_back(e.path());
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else {
      files.push_back(s);
    }
  }
  if (files.empty())
    throw Error("--shapes: no OBJ but the neutral in " + o.shapes.front().string());
  const float to_metres = static_cast<float>(1.0 / o.scale);
  const Eigen::MatrixX3f rest_m = rest.vertices * to_metres;

  FaceModel::MeshSource head;
  head.name = rest.name;
  head.generator = "facemo-face import (synth/obj_head.cc)";
  head.rest = rest_m;
  head.triangles = rest.triangles;
  head.normals = Eigen::MatrixX3f::Zero(rest_m.rows(), 3);
  for (const auto& t : rest.triangles) {
    const Eigen::Vector3f a = rest_m.row(t[0]), b = rest_m.row(t[1]), c = rest_m.row(t[2]);
    const Eigen::RowVector3f n = (b - a).cross(c - a).transpose();  // area-weighted
    for (int k = 0; k < 3; ++k) head.normals.row(t[k]) += n;
  }
  for (Eigen::Index i = 0; i < head.normals.rows(); ++i) {
    if (head.normals.row(i).norm() < 1e-20f) head.normals.row(i) = Eigen::RowVector3f(0, 0, 1);
    head.normals.row(i).normalize();
  }
  ImportObjSummary summary;
  std::set<std::string> seen;
  for (const auto& f : files) {
    const std::string name = f.stem().string();
    if (!seen.insert(name).second)
      throw Error(f.string() + ": a second shape named " + name + " (one file per shape)");
    const ObjMesh shape = ReadObj(f);
    if (shape.vertices.rows() != rest.vertices.rows())
      ThrowFieldError(f.string(), "v",
                      std::to_string(rest.vertices.rows()) + " vertices, as the neutral " +
                          o.neutral.string() + " has (a shape's vertices match the neutral's " +
                          "by index: export it from the same mesh)",
                      std::to_string(shape.vertices.rows()));
    head.target_names.push_back(name);
    head.deltas.push_back(shape.vertices * to_metres - rest_m);
    summary.targets.push_back(name);
    if (head.deltas.back().cwiseAbs().maxCoeff() == 0.0f) summary.still.push_back(name);
  }
  FaceModel::FromMesh(head, o.out).WriteGlb(o.out);
  summary.vertices = static_cast<int>(rest.vertices.rows());
  summary.triangles = static_cast<int>(rest.triangles.size());
  return summary;
}

}  // namespace facemo::synth
