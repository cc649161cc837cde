#include "preprocess/pairs.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <Eigen/SVD>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/labels.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/output_folder.h"
#include "core/take.h"
#include "preprocess/sync.h"

namespace facemo::preprocess {
namespace {

std::filesystem::path PhonesOf(const std::filesystem::path& folder, const Take& take) {
  if (auto it = take.attachments.find("phones"); it != take.attachments.end())
    return folder / it->second;
  // The synthetic performer's truth, until facemo-align lands.
  if (std::filesystem::exists(folder / "truth" / "phones.lab"))
    return folder / "truth" / "phones.lab";
  throw Error(folder.string() +
              ": phone labels: expected a 'phones' file in take.json or truth/phones.lab");
}

struct Candidate {
  size_t take_idx;
  int64_t frame;
  std::string phone, viseme, expression;
  Eigen::VectorXd x;  // marker coordinates used for the PCA
};

// A take as the pairs read it: its markers and labels, its video's clock against take.wav.
struct TakeData {
  std::filesystem::path folder;
  Take take;
  SyncResult sync;
  double fps = 0;
  int64_t video_frames = 0;
};

TakeData ReadTakeAndSync(const std::filesystem::path& folder) {
  TakeData d{folder, ReadTakeFolder(folder, {.verify_checksums = true, .read_audio = false}), {}};
  if (!d.take.video) throw Error("expected a reference video in take.json");
  d.sync = SyncFiles(folder / "take.wav", *d.take.video);
  cv::VideoCapture cap(d.take.video->string(), cv::CAP_FFMPEG);
  d.fps = cap.get(cv::CAP_PROP_FPS);
  d.video_frames = static_cast<int64_t>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  if (!cap.isOpened() || !(d.fps > 0) || d.video_frames <= 0) {
    throw Error(d.take.video->string() + ": cannot decode the video (OpenCV/FFmpeg)");
  }
  return d;
}

// Mocap time t sits at video-clock time (t - offset)(1 + drift).
int64_t VideoFrameOf(const TakeData& d, int64_t mocap_frame) {
  const double time_s = static_cast<double>(mocap_frame) / d.take.markers.rate_hz;
  const double video_s = (time_s - d.sync.offset_s) * (1.0 + d.sync.drift_ppm * 1e-6);
  return std::llround(video_s * d.fps);
}

// The middle frame of every phone of take `take_idx` that the video shows, with every used
// marker seen.
void AddPhoneMiddles(const TakeData& d, size_t take_idx, const std::vector<int>& used,
                     const VisemeTable& visemes, std::vector<Candidate>& candidates) {
  const MarkerTrajectories& m = d.take.markers;
  for (const TimedLabel& p : ReadLabelFile(PhonesOf(d.folder, d.take))) {
    const int64_t f = std::llround(0.5 * (p.start_s + p.end_s) * m.rate_hz);
    if (f < 0 || f >= m.frame_count) continue;
    // Only instants the video shows (it may start after or end before the mocap).
    const int64_t video_frame = VideoFrameOf(d, f);
    if (video_frame < 0 || video_frame >= d.video_frames - 1) continue;
    bool all = true;
    Eigen::VectorXd x(3 * static_cast<Eigen::Index>(used.size()));
    for (size_t i = 0; i < used.size() && all; ++i) {
      all = SampleHasPosition(m.flags[m.sample_index(f, used[i])]);
      x.segment<3>(3 * static_cast<Eigen::Index>(i)) = m.position(f, used[i]).cast<double>();
    }
    if (!all) continue;
    const std::string viseme = visemes.ClassOf(p.label);
    candidates.push_back(
        {take_idx, f, p.label, viseme.empty() ? "unknown" : viseme, d.take.manifest.expression, x});
  }
}

// The PCA of the candidates (rows: frames).
struct CandidatePca {
  Eigen::RowVectorXd mean;
  Eigen::MatrixXd basis;  // coordinates x dims
  Eigen::MatrixXd coeff;  // candidates x dims
  double variance_kept = 0;
};

CandidatePca FitPca(const std::vector<Candidate>& candidates, int pca_dims) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(candidates.size()), candidates[0].x.size());
  for (size_t i = 0; i < candidates.size(); ++i)
    x.row(static_cast<Eigen::Index>(i)) = candidates[i].x.transpose();
  CandidatePca pca;
  pca.mean = x.colwise().mean();
  const Eigen::MatrixXd centred = x.rowwise() - pca.mean;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinV);
  const int dims = std::min<int>(pca_dims, static_cast<int>(svd.matrixV().cols()));
  pca.basis = svd.matrixV().leftCols(dims);
  pca.coeff = centred * pca.basis;
  const double total_var = svd.singularValues().squaredNorm();
  const double kept = svd.singularValues().head(dims).squaredNorm();
  pca.variance_kept = total_var > 0 ? kept / total_var : 0.0;
  return pca;
}

// One per (viseme, expression) stratum first (the candidate nearest its stratum's mean), then
// farthest-point sampling in the PCA space up to `count`; in take and frame order.
std::vector<size_t> SelectPairs(const std::vector<Candidate>& candidates,
                                const Eigen::MatrixXd& coeff, int count) {
  std::map<std::pair<std::string, std::string>, std::vector<size_t>> strata;
  for (size_t i = 0; i < candidates.size(); ++i)
    strata[{candidates[i].viseme, candidates[i].expression}].push_back(i);
  auto row = [&](size_t i) { return coeff.row(static_cast<Eigen::Index>(i)); };
  std::vector<size_t> chosen;
  for (const auto& [key, members] : strata) {
    Eigen::VectorXd centre = Eigen::VectorXd::Zero(coeff.cols());
    for (size_t i : members) centre += row(i).transpose();
    centre /= static_cast<double>(members.size());
    size_t best = members[0];
    for (size_t i : members) {
      if ((row(i).transpose() - centre).norm() < (row(best).transpose() - centre).norm()) best = i;
    }
    chosen.push_back(best);
  }
  std::vector<double> dist(candidates.size(), INFINITY);
  auto update = [&](size_t c) {
    for (size_t i = 0; i < candidates.size(); ++i)
      dist[i] = std::min(dist[i], (row(i) - row(c)).norm());
  };
  for (size_t c : chosen) update(c);
  while (static_cast<int>(chosen.size()) <
         std::min<int>(count, static_cast<int>(candidates.size()))) {
    const size_t far =
        static_cast<size_t>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    if (dist[far] <= 0) break;
    chosen.push_back(far);
    update(far);
  }
  std::sort(chosen.begin(), chosen.end(), [&](size_t a, size_t b) {
    return std::tie(candidates[a].take_idx, candidates[a].frame) <
           std::tie(candidates[b].take_idx, candidates[b].frame);
  });
  return chosen;
}

// The video frame of each chosen pair as images/pNNN.png in `folder`; returns the pairs'
// records and appends their rows to `weights`.
nlohmann::json WritePairImages(const std::vector<TakeData>& data,
                               const std::vector<Candidate>& candidates,
                               const std::vector<size_t>& chosen, const CandidatePca& pca,
                               size_t n_markers, size_t n_blendshapes,
                               const std::filesystem::path& folder, std::string& weights,
                               Progress& progress) {
  nlohmann::json pairs = nlohmann::json::array();
  progress.Begin("pairs: video frames", static_cast<int64_t>(chosen.size()));
  size_t next = 0;
  for (size_t t = 0; t < data.size(); ++t) {
    std::vector<std::pair<int64_t, size_t>> wanted;  // video frame, candidate
    const TakeData& d = data[t];
    cv::VideoCapture cap(d.take.video->string(), cv::CAP_FFMPEG);
    for (size_t c : chosen) {
      if (candidates[c].take_idx == t) wanted.emplace_back(VideoFrameOf(d, candidates[c].frame), c);
    }
    if (wanted.empty()) continue;
    if (!cap.isOpened() || !(d.fps > 0))
      throw Error(d.take.video->string() + ": cannot decode the video (OpenCV/FFmpeg)");
    std::sort(wanted.begin(), wanted.end());
    cv::Mat frame;
    int64_t index = -1;
    for (const auto& [video_frame, c] : wanted) {
      // Decode in order (exact, unlike seeking in long-GOP H.264).
      while (index < video_frame && cap.read(frame)) ++index;
      if (index != video_frame || video_frame < 0) {
        throw Error(d.take.video->string() + ": video frame " + std::to_string(video_frame) +
                    ": expected inside the video (" + std::to_string(index + 1) + " frames)");
      }
      char id[32];
      std::snprintf(id, sizeof id, "p%03zu", next++);
      const std::string image = std::string("images/") + id + ".png";
      if (!cv::imwrite((folder / image).string(), frame))
        throw Error((folder / image).string() + ": cannot write the image");
      const Candidate& cd = candidates[c];
      nlohmann::json markers = nlohmann::json::array();
      for (size_t i = 0; i < n_markers; ++i)
        markers.push_back({cd.x(3 * static_cast<Eigen::Index>(i)),
                           cd.x(3 * static_cast<Eigen::Index>(i) + 1),
                           cd.x(3 * static_cast<Eigen::Index>(i) + 2)});
      std::vector<double> coords(static_cast<size_t>(pca.coeff.cols()));
      for (size_t k = 0; k < coords.size(); ++k)
        coords[k] = pca.coeff(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(k));
      pairs.push_back({{"id", id},
                       {"take", d.folder.string()},
                       {"mocap_frame_index", cd.frame},
                       {"time_s", static_cast<double>(cd.frame) / d.take.markers.rate_hz},
                       {"video_frame_index", video_frame},
                       {"image", image},
                       {"phone", cd.phone},
                       {"viseme", cd.viseme},
                       {"expression", cd.expression},
                       {"pca", coords},
                       {"markers_mm", markers}});
      weights += std::string(id) + "," + image + std::string(n_blendshapes, ',') + "\n";
      progress.Advance();
    }
  }
  progress.End();
  return pairs;
}

}  // namespace

void PairsOptions::Check() const {
  CheckRange("count", count, 1, 10000);
  CheckRange("pca_dims", pca_dims, 1, 64);
}

std::vector<std::string> ReadBlendshapeNames(const std::filesystem::path& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const bool binary = path.extension() == ".glb" || path.extension() == ".GLB";
  const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path.string())
                         : loader.LoadASCIIFromFile(&model, &err, &warn, path.string());
  if (!ok)
    throw Error(path.string() + ": cannot read glTF: " + err);  // tinygltf's strings, wrapped once
  std::vector<std::string> names;
  for (const auto& mesh : model.meshes) {
    bool has_targets = false;
    for (const auto& prim : mesh.primitives) has_targets = has_targets || !prim.targets.empty();
    if (!has_targets || !mesh.extras.Has("targetNames")) continue;
    const tinygltf::Value& v = mesh.extras.Get("targetNames");
    std::vector<std::string> these;
    for (size_t i = 0; i < v.ArrayLen(); ++i)
      these.push_back(v.Get(static_cast<int>(i)).Get<std::string>());
    if (names.empty())
      names = these;
    else if (these != names)
      throw Error(path.string() + ": mesh '" + mesh.name +
                  "': targetNames differ from the other meshes'");
  }
  if (names.empty())
    throw Error(path.string() + ": expected meshes with morph targets and mesh.extras.targetNames");
  return names;
}

PairsSummary MakePairs(const std::vector<std::filesystem::path>& takes,
                       const std::filesystem::path& out, const PairsOptions& o,
                       Progress& progress) {
  o.Check();
  if (std::filesystem::exists(out))
    throw Error(out.string() + ": already exists; nothing is overwritten");
  if (takes.empty()) throw UsageError("pairs: expected at least one take folder");
  const VisemeTable visemes = o.visemes ? ReadVisemeTable(*o.visemes) : DefaultVisemeTable();
  std::vector<std::string> blendshapes = o.blendshapes;
  if (o.face) blendshapes = ReadBlendshapeNames(*o.face);

  // 1. Candidates: the middle frame of every phone of every take, with all used markers seen.
  std::vector<TakeData> data;
  std::vector<Candidate> candidates;
  std::vector<int>
      used;  // marker indices in the PCA (the first take's labels; all takes have them)
  progress.Begin("pairs: sync and read takes", static_cast<int64_t>(takes.size()));
  for (const auto& folder : takes) {
    WithContext("take " + folder.string(), [&] {
      TakeData d = ReadTakeAndSync(folder);
      if (used.empty()) {
        for (int k = 0; k < d.take.markers.marker_count(); ++k) {
          const std::string& l = d.take.markers.labels[static_cast<size_t>(k)];
          if (std::find(o.exclude_markers.begin(), o.exclude_markers.end(), l) ==
              o.exclude_markers.end())
            used.push_back(k);
        }
      } else if (d.take.markers.labels != data.front().take.markers.labels) {
        throw Error("expected the same marker labels as " + data.front().folder.string());
      }
      AddPhoneMiddles(d, data.size(), used, visemes, candidates);
      data.push_back(std::move(d));
    });
    progress.Advance();
  }
  progress.End();
  if (candidates.empty()) throw Error("pairs: no phone-middle frame with every marker seen");

  // 2. The PCA, 3. the selection, 4. the images (the folder appears whole or not at all).
  const CandidatePca pca = FitPca(candidates, o.pca_dims);
  const std::vector<size_t> chosen = SelectPairs(candidates, pca.coeff, o.count);
  OutputFolder folder(out, "images");
  std::string weights = "pair_id,image";
  for (const auto& b : blendshapes) weights += "," + b;
  weights += "\n";
  const nlohmann::json pairs =
      WritePairImages(data, candidates, chosen, pca, used.size(), blendshapes.size(),
                      folder.partial(), weights, progress);

  std::vector<std::string> marker_labels;
  for (int k : used)
    marker_labels.push_back(data.front().take.markers.labels[static_cast<size_t>(k)]);
  std::set<std::string> classes, expressions;
  for (const auto& p : pairs) {
    classes.insert(p["viseme"].get<std::string>());
    expressions.insert(p["expression"].get<std::string>());
  }
  const std::vector<double> mean_v(pca.mean.data(), pca.mean.data() + pca.mean.size());
  nlohmann::json components = nlohmann::json::array();
  for (Eigen::Index k = 0; k < pca.basis.cols(); ++k) {
    std::vector<double> col(pca.basis.col(k).data(), pca.basis.col(k).data() + pca.basis.rows());
    components.push_back(col);
  }
  WriteJsonFile(
      folder.partial() / "pairs.json",
      {{"format", "facemo-pairs"},
       {"version", 1},
       {"face", o.face ? o.face->string() : ""},
       {"blendshapes", blendshapes},
       {"markers", marker_labels},
       {"pca",
        {{"mean_mm", mean_v}, {"components", components}, {"variance_kept", pca.variance_kept}}},
       {"viseme_classes", std::vector<std::string>(classes.begin(), classes.end())},
       {"expressions", std::vector<std::string>(expressions.begin(), expressions.end())},
       {"pairs", pairs}});
  WriteTextFileAtomically(folder.partial() / "weights.csv", weights);
  WriteTextFileAtomically(folder.partial() / "visemes.txt", FormatVisemeTable(visemes));
  folder.Commit();
  return {static_cast<int>(pairs.size()), static_cast<int>(classes.size()),
          static_cast<int>(expressions.size()), static_cast<int>(blendshapes.size())};
}

}  // namespace facemo::preprocess
