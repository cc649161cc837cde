#include "synth/frames.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/face_model.h"
#include "core/labels.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/phonesets.h"
#include "core/textgrid.h"
#include "synth/lip_seal.h"
#include "synth/preview.h"

namespace facemo::synth {
namespace {

constexpr uintmax_t kMaxWeightsBytes = uintmax_t{1} << 30;

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  for (size_t i = 0; i <= line.size(); ++i) {
    if (i == line.size() || line[i] == ',') {
      out.push_back(line.substr(start, i - start));
      start = i + 1;
    }
  }
  return out;
}

// The frame index with the largest score while speaking: from the first phone that is not a
// pause to the end of the last (given phones), else away from the first and last 0.2 s.
Eigen::Index ArgBest(const WeightCurves& w, const std::vector<TimedLabel>& phones,
                     const Eigen::VectorXd& score, bool largest) {
  Eigen::Index best = -1;
  double from = 0.2, to = w.times_s.back() - 0.2;
  bool spoken = false;
  for (const auto& p : phones) {
    if (IsPauseLabel(p.label) || p.label.empty()) continue;
    if (!spoken) from = p.start_s;
    to = p.end_s, spoken = true;
  }
  for (Eigen::Index f = 0; f < score.size(); ++f) {
    const double t = w.times_s[static_cast<size_t>(f)];
    if (w.times_s.size() > 2 && (t < from || t > to)) continue;
    if (best < 0 || (largest ? score(f) > score(best) : score(f) < score(best))) best = f;
  }
  return best < 0 ? 0 : best;
}

Eigen::VectorXd Row(const WeightCurves& w, const std::string& name, const std::string& why) {
  const auto it = std::find(w.names.begin(), w.names.end(), name);
  if (it == w.names.end())
    throw Error(w.source + ": --at " + why + " needs a column " + name + ", which it lacks");
  return w.values.row(it - w.names.begin()).transpose();
}

// closure: the middle of the bilabial phone (p, b, m) where the head's lips meet best (the least
// of its lip pairs' widest gap, synth/lip_seal.h), else while speaking; on a head whose lips
// cannot be found, the bilabial with the least jawOpen, else the least jawOpen while speaking.
// open: the most jawOpen; smile: the most mouthSmile* (or VRM happy).
double MomentTime(const WeightCurves& w, const std::vector<TimedLabel>& phones,
                  const std::optional<LipSeal>& lips, const std::string& moment) {
  if (moment == "open") {
    // The widest the head's lips are apart (a head whose jawOpen moves nothing still opens its
    // mouth), else the most jawOpen.
    const Eigen::VectorXd score =
        lips ? Eigen::VectorXd(lips->Gaps(w.names, w.values).colwise().maxCoeff().transpose())
             : Row(w, "jawOpen", "open");
    return w.times_s[static_cast<size_t>(ArgBest(w, phones, score, true))];
  }
  if (moment == "closure") {
    // How far apart the lips are at a time: the widest lip pair, else jawOpen.
    const auto jaw = std::find(w.names.begin(), w.names.end(), "jawOpen") - w.names.begin();
    if (!lips && jaw == static_cast<Eigen::Index>(w.names.size()))
      throw Error(w.source +
                  ": --at closure needs the head's lips or a jawOpen column, and it has neither");
    auto apart = [&](const Eigen::MatrixXd& weights) -> Eigen::VectorXd {
      if (lips) return lips->Gaps(w.names, weights).colwise().maxCoeff().transpose();
      return weights.row(jaw).transpose();
    };
    double best_t = -1, best = 0;
    for (const auto& [a, b] : BilabialSpans(phones)) {
      const double t = 0.5 * (a + b);
      const double v = apart(w.At(t))(0);
      if (best_t < 0 || v < best) best_t = t, best = v;
    }
    return best_t >= 0 ? best_t
                       : w.times_s[static_cast<size_t>(ArgBest(w, phones, apart(w.values), false))];
  }
  // smile
  Eigen::VectorXd smile = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(w.times_s.size()));
  bool any = false;
  for (size_t k = 0; k < w.names.size(); ++k) {
    if (w.names[k].rfind("mouthSmile", 0) == 0 || w.names[k] == "happy") {
      smile += w.values.row(static_cast<Eigen::Index>(k)).transpose();
      any = true;
    }
  }
  if (!any)
    throw Error("weights.csv: smile needs a mouthSmile* or happy column, which the face lacks");
  return w.times_s[static_cast<size_t>(ArgBest(w, phones, smile, true))];
}

}  // namespace

Eigen::VectorXd WeightCurves::At(double t) const {
  const auto it = std::upper_bound(times_s.begin(), times_s.end(), t);
  if (it == times_s.begin()) return values.col(0);
  if (it == times_s.end()) return values.col(values.cols() - 1);
  const auto i1 = static_cast<Eigen::Index>(it - times_s.begin());
  const Eigen::Index i0 = i1 - 1;
  const double t0 = times_s[static_cast<size_t>(i0)], t1 = times_s[static_cast<size_t>(i1)];
  const double u = t1 > t0 ? (t - t0) / (t1 - t0) : 0;
  return values.col(i0) + u * (values.col(i1) - values.col(i0));
}

WeightCurves ReadWeightsCsv(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(file + ": cannot read: " + ec.message());
  if (size > kMaxWeightsBytes)
    ThrowFieldError(file, "size", "at most 1 GiB", std::to_string(size) + " bytes");
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<size_t>(size), '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(size)))
    throw Error(file + ": cannot read");
  std::istringstream lines(text);
  std::string line;
  WeightCurves w;
  w.source = file;
  if (!std::getline(lines, line))
    ThrowFieldError(file, "line 1", "a header time_s,NAME,...", "nothing");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const auto header = SplitCommas(line);
  if (header.size() < 2 || header[0] != "time_s")
    ThrowFieldError(file, "line 1", "a header time_s,NAME,...", line.substr(0, 60));
  for (size_t k = 1; k < header.size(); ++k) {
    if (header[k].empty())
      ThrowFieldError(file, "line 1 column " + std::to_string(k + 1), "a name", "nothing");
    w.names.emplace_back(header[k]);
  }
  // A row holds at least two bytes a value: the file bounds the frames.
  std::vector<double> values;
  int64_t number = 1;
  while (std::getline(lines, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto fields = SplitCommas(line);
    const std::string where = "line " + std::to_string(number);
    if (fields.size() != header.size())
      ThrowFieldError(file, where, std::to_string(header.size()) + " fields",
                      std::to_string(fields.size()));
    double t = 0;
    if (!ParseNumber(fields[0], t) || !std::isfinite(t))
      ThrowFieldError(file, where + " time_s", "a number", std::string(fields[0]).substr(0, 30));
    if (!w.times_s.empty() && !(t > w.times_s.back()))
      ThrowFieldError(file, where + " time_s", "a time after " + FormatFixed(w.times_s.back(), 6),
                      std::string(fields[0]));
    w.times_s.push_back(t);
    for (size_t k = 1; k < fields.size(); ++k) {
      double v = 0;
      if (!ParseNumber(fields[k], v) || !std::isfinite(v))
        ThrowFieldError(file, where + " " + w.names[k - 1], "a number",
                        std::string(fields[k]).substr(0, 30));
      values.push_back(v);
    }
  }
  if (w.times_s.empty()) ThrowFieldError(file, "rows", "at least one frame", "none");
  const auto n = static_cast<Eigen::Index>(w.names.size());
  const auto frames = static_cast<Eigen::Index>(w.times_s.size());
  w.values = Eigen::Map<const Eigen::MatrixXd>(values.data(), n, frames);
  return w;
}

void RenderFramesOptions::Check() const {
  if (face.empty()) throw UsageError("--face: expected the head to draw");
  if (weights.empty()) throw UsageError("--weights: expected a synthesis's weights.csv");
  if (out.empty()) throw UsageError("-o: expected a folder for the PNGs");
  if (at.empty()) throw UsageError("--at: expected closure, open, smile or a time in seconds");
  CheckOption(size_px >= 64 && size_px <= 4096, "--size", size_px, "64 to 4096 pixels");
  if (renderer != "gl" && renderer != "sketch")
    throw UsageError("--renderer: expected gl or sketch, found '" + renderer + "'");
  for (const auto& a : at) {
    double t = 0;
    if (a != "closure" && a != "open" && a != "smile" && !(ParseNumber(a, t) && t >= 0))
      throw UsageError("--at: expected closure, open, smile or seconds >= 0, found '" + a + "'");
  }
}

std::vector<TimedLabel> ReadPhones(const std::filesystem::path& path) {
  if (path.extension() != ".TextGrid") return ReadLabelFile(path);
  const TextGrid g = ReadTextGrid(path);
  const TextGridTier* t = g.Find("phones");
  if (t == nullptr) ThrowFieldError(path.string(), "tier", "a tier named phones", "none");
  return t->items;
}

RenderFramesSummary RunRenderFrames(const RenderFramesOptions& o) {
  o.Check();
  const WeightCurves w = ReadWeightsCsv(o.weights);
  const std::vector<TimedLabel> phones =
      o.phones.empty() ? std::vector<TimedLabel>{} : ReadPhones(o.phones);
  // The moments the weights alone place first (a missing column is the weights' fault, named
  // before the head is read), then the closure, which looks at the head's lips.
  RenderFramesSummary summary;
  for (const auto& a : o.at) {
    RenderedFrame f;
    double t = 0;
    if (ParseNumber(a, t)) {
      f.name = "t" + FormatFixed(t, 3);
      f.time_s = t;
    } else {
      f.name = a;
      // (closure and open look at the head's lips, below; checked here against the columns)
      if (a == "smile") f.time_s = MomentTime(w, phones, std::nullopt, a);
      const auto& openers = MouthOpeners();
      if (a == "open" && std::none_of(openers.begin(), openers.end(), [&](const std::string& n) {
            return std::find(w.names.begin(), w.names.end(), n) != w.names.end();
          }))
        throw Error(w.source +
                    ": --at open needs a column jawOpen (or another shape that opens "
                    "the mouth: mouthOpen, viseme_aa, aa), which it lacks");
    }
    f.png = o.out / (f.name + ".png");
    if (std::filesystem::exists(f.png))
      throw Error(f.png.string() + ": exists (facemo-face render does not overwrite)");
    summary.frames.push_back(f);
  }
  const FaceModel face = FaceModel::Load(o.face);
  const std::optional<LipSeal> lips = FindLipSeal(face);
  for (auto& f : summary.frames)
    if (f.name == "closure" || f.name == "open") f.time_s = MomentTime(w, phones, lips, f.name);
  PreviewRenderer renderer(face, w.names, o.size_px, o.renderer);
  summary.renderer = renderer.description();
  std::filesystem::create_directories(o.out);
  double seconds = 0;
  for (const auto& f : summary.frames) {
    cv::Mat image(o.size_px, o.size_px, CV_8UC3);
    const auto start = std::chrono::steady_clock::now();
    renderer.Render(w.At(f.time_s), image.data);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::vector<uchar> png;
    if (!cv::imencode(".png", image, png)) throw Error(f.png.string() + ": cannot encode the PNG");
    WriteTextFileAtomically(
        f.png, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  }
  summary.render_ms = 1000.0 * seconds / static_cast<double>(summary.frames.size());
  return summary;
}

}  // namespace facemo::synth
