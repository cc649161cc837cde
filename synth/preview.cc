#include "synth/preview.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/video.h"
#include "synth/render_gl.h"

namespace facemo::synth {
namespace {

struct View {
  Eigen::Vector3d centre;
  double px_per_unit = 1.0;
  int size = 480;
};

Eigen::MatrixX3d WorldRest(const FaceMeshGeometry& g) {
  Eigen::MatrixX3d p = g.rest.cast<double>();
  const Eigen::Matrix3d r = g.world_from_mesh.block<3, 3>(0, 0);
  const Eigen::Vector3d t = g.world_from_mesh.block<3, 1>(0, 3);
  return ((p * r.transpose()).rowwise() + t.transpose()).eval();
}

View FitView(const std::vector<FaceMeshGeometry>& meshes, int size) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const auto& g : meshes) {
    const Eigen::MatrixX3d p = WorldRest(g);
    if (p.rows() == 0) continue;
    lo = lo.cwiseMin(p.colwise().minCoeff().transpose());
    hi = hi.cwiseMax(p.colwise().maxCoeff().transpose());
  }
  if (!(hi.x() > lo.x())) throw Error("preview: the face has no vertices");
  View v;
  v.size = size;
  v.centre = 0.5 * (lo + hi);
  // Room below for the jaw opening and the captions.
  v.px_per_unit = 0.72 * size / std::max(hi.x() - lo.x(), hi.y() - lo.y());
  v.centre.y() -= 0.06 * (hi.y() - lo.y());
  return v;
}

cv::Scalar MeshColour(const std::string& name, size_t index) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n.find("teeth") != std::string::npos) return {225, 230, 235};
  if (n.find("eye") != std::string::npos) return {70, 60, 50};
  if (n.find("tongue") != std::string::npos) return {120, 110, 190};
  return index == 0 || n.find("head") != std::string::npos || n.find("face") != std::string::npos
             ? cv::Scalar(125, 160, 205)
             : cv::Scalar(150, 150, 150);
}

void Render(const std::vector<FaceMeshGeometry>& meshes, const std::vector<std::vector<int>>& rows,
            const Eigen::VectorXd& w, const View& view, cv::Mat& img) {
  img.setTo(cv::Scalar(40, 34, 30));
  struct Tri {
    double depth;
    cv::Point pts[3];
    cv::Scalar colour;
  };
  std::vector<Tri> tris;
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.5, 1.0).normalized();
  for (size_t m = 0; m < meshes.size(); ++m) {
    const auto& g = meshes[m];
    Eigen::MatrixX3d p = g.rest.cast<double>();
    for (size_t t = 0; t < g.deltas.size(); ++t) {
      const int r = rows[m][t];
      if (r >= 0 && w(r) != 0.0) p += w(r) * g.deltas[t].cast<double>();
    }
    const Eigen::Matrix3d rot = g.world_from_mesh.block<3, 3>(0, 0);
    p = ((p * rot.transpose()).rowwise() + g.world_from_mesh.block<3, 1>(0, 3).transpose()).eval();
    const cv::Scalar base = MeshColour(g.name, m);
    for (const auto& t : g.triangles) {
      const Eigen::Vector3d a = p.row(t[0]), b = p.row(t[1]), c = p.row(t[2]);
      Eigen::Vector3d n = (b - a).cross(c - a);
      const double len = n.norm();
      if (len <= 0) continue;
      n /= len;
      const double shade = 0.35 + 0.65 * std::abs(n.dot(light));
      Tri tri;
      tri.depth = (a.z() + b.z() + c.z()) / 3.0;
      const Eigen::Vector3d* v[3] = {&a, &b, &c};
      for (int k = 0; k < 3; ++k) {
        const double x = (v[k]->x() - view.centre.x()) * view.px_per_unit + view.size / 2.0;
        const double y = view.size / 2.0 - (v[k]->y() - view.centre.y()) * view.px_per_unit;
        tri.pts[k] =
            cv::Point(static_cast<int>(std::lround(x * 16)), static_cast<int>(std::lround(y * 16)));
      }
      tri.colour = base * shade;
      tris.push_back(tri);
    }
  }
  std::sort(tris.begin(), tris.end(), [](const Tri& x, const Tri& y) { return x.depth < y.depth; });
  for (const auto& t : tris) cv::fillConvexPoly(img, t.pts, 3, t.colour, cv::LINE_AA, 4);
}

std::vector<std::vector<int>> RowsOf(const std::vector<FaceMeshGeometry>& meshes,
                                     const std::vector<std::string>& names) {
  std::vector<std::vector<int>> rows;
  for (const auto& g : meshes) {
    std::vector<int> r;
    for (const auto& n : g.target_names) {
      const auto it = std::find(names.begin(), names.end(), n);
      r.push_back(it == names.end() ? -1 : static_cast<int>(it - names.begin()));
    }
    r.resize(g.deltas.size(), -1);
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

void RenderFace(const std::vector<FaceMeshGeometry>& meshes, const std::vector<std::string>& names,
                const Eigen::VectorXd& weights, int size_px, unsigned char* bgr) {
  cv::Mat img(size_px, size_px, CV_8UC3, bgr);
  Render(meshes, RowsOf(meshes, names), weights, FitView(meshes, size_px), img);
}

struct PreviewRenderer::State {
  std::unique_ptr<FaceRenderer> gl;
  std::vector<FaceMeshGeometry> meshes;  // the sketch's
  std::vector<std::vector<int>> rows;
  View view;
  int size = 480;
};

PreviewRenderer::PreviewRenderer(const FaceModel& face, const std::vector<std::string>& names,
                                 int size_px, const std::string& renderer)
    : state_(std::make_unique<State>()) {
  if (renderer != "gl" && renderer != "sketch")
    throw UsageError("--renderer: expected gl or sketch, found '" + renderer + "'");
  state_->size = size_px;
  if (renderer == "gl") {
    try {
      state_->gl = std::make_unique<FaceRenderer>(face.Scene(), names, size_px, size_px);
      description_ = "OpenGL ES (" + state_->gl->description() + ")";
      return;
    } catch (const Error& e) {
      LogWarning(std::string(e.what()) + ": drawing with the sketch renderer instead");
    }
  }
  for (const auto& m : face.morph_meshes()) state_->meshes.push_back(face.Geometry(m));
  state_->rows = RowsOf(state_->meshes, names);
  state_->view = FitView(state_->meshes, size_px);
  description_ = "sketch (flat-shaded morphable meshes, painter's order)";
}

PreviewRenderer::~PreviewRenderer() = default;

void PreviewRenderer::Render(const Eigen::VectorXd& weights, unsigned char* bgr) {
  if (state_->gl) return state_->gl->Render(weights, bgr);
  cv::Mat img(state_->size, state_->size, CV_8UC3, bgr);
  facemo::synth::Render(state_->meshes, state_->rows, weights, state_->view, img);
}

PreviewSummary WritePreview(const std::filesystem::path& path, const FaceModel& face,
                            const std::vector<std::string>& names, const Eigen::MatrixXd& weights,
                            double rate_hz, const std::vector<TimedLabel>& phones,
                            const Audio& audio, const PreviewOptions& options) {
  if (weights.cols() == 0) throw Error(path.string() + ": no frames to render");
  const double duration = (weights.cols() - 1) / rate_hz;
  const auto frames = static_cast<int64_t>(std::floor(duration * options.fps)) + 1;
  PreviewRenderer renderer(face, names, options.size_px, options.renderer);
  VideoSpec spec;
  spec.width = spec.height = options.size_px;
  spec.rate_num = static_cast<int>(std::lround(options.fps * 1000));
  spec.rate_den = 1000;
  spec.crf = 23;
  double render_s = 0;
  WriteMp4(
      path, spec, frames,
      [&](int64_t k, unsigned char* bgr) {
        cv::Mat img(options.size_px, options.size_px, CV_8UC3, bgr);
        const double t = k / options.fps;
        // Weights at t, linear between the synthesis frames.
        const double x = std::clamp(t * rate_hz, 0.0, static_cast<double>(weights.cols() - 1));
        const auto i0 = static_cast<Eigen::Index>(std::floor(x));
        const Eigen::Index i1 = std::min<Eigen::Index>(i0 + 1, weights.cols() - 1);
        const Eigen::VectorXd w = weights.col(i0) + (x - i0) * (weights.col(i1) - weights.col(i0));
        const auto start = std::chrono::steady_clock::now();
        renderer.Render(w, bgr);
        render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::string phone;
        for (const auto& p : phones)
          if (t >= p.start_s && t < p.end_s) phone = p.label;
        const double fs = options.size_px / 960.0;
        cv::putText(img, options.caption, cv::Point(12, static_cast<int>(30 * fs * 2)),
                    cv::FONT_HERSHEY_SIMPLEX, fs * 1.2, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
        cv::putText(img, FormatFixed(t, 2) + " s  " + phone,
                    cv::Point(12, options.size_px - static_cast<int>(24 * fs * 2)),
                    cv::FONT_HERSHEY_SIMPLEX, fs * 1.4, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
      },
      audio);
  PreviewSummary summary;
  summary.frames = frames;
  summary.renderer = renderer.description();
  summary.render_ms = 1000.0 * render_s / static_cast<double>(frames);
  return summary;
}

}  // namespace facemo::synth
