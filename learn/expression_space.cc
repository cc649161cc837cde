#include "learn/expression_space.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/take.h"
#include "learn/coarticulation.h"
#include "learn/model_json.h"

namespace facemo::learn {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<const TimedLabel*> Spoken(const std::vector<TimedLabel>& phones) {
  std::vector<const TimedLabel*> out;
  for (const auto& p : phones) {
    if (p.label != "sil") out.push_back(&p);
  }
  return out;
}

double Interpolate(const std::vector<std::pair<double, double>>& anchors, double x) {
  if (x <= anchors.front().first) return anchors.front().second + (x - anchors.front().first);
  if (x >= anchors.back().first) return anchors.back().second + (x - anchors.back().first);
  auto it = std::upper_bound(anchors.begin(), anchors.end(), x,
                             [](double v, const auto& a) { return v < a.first; });
  const auto& b = *it;
  const auto& a = *(it - 1);
  if (b.first - a.first <= 0) return a.second;
  return a.second + (x - a.first) / (b.first - a.first) * (b.second - a.second);
}

}  // namespace

std::vector<std::string> DefaultExcludedMarkers() {
  return {"LID_UP_L", "LID_LOW_L", "LID_UP_R", "LID_LOW_R"};
}

FaceTake ReadFaceTake(const std::filesystem::path& folder,
                      const std::vector<std::string>& exclude) {
  const Take take = WithContext("take " + folder.string(), [&] {
    return ReadTakeFolder(folder, {.verify_checksums = true, .read_audio = false});
  });
  return FaceTakeFromTake(take, folder, exclude);
}

FaceTake FaceTakeFromTake(const Take& take, const std::filesystem::path& folder,
                          const std::vector<std::string>& exclude) {
  std::vector<std::string> markers;
  for (const auto& l : take.markers.labels) {
    if (std::find(exclude.begin(), exclude.end(), l) == exclude.end()) markers.push_back(l);
  }
  // The lip-take builder selects the markers, checks the take and reads its phones.
  LipTake t = LipTakeFromTake(take, folder, markers);
  FaceTake f;
  f.name = t.name;
  f.sentence = t.sentence;
  f.expression = t.expression;
  f.rate_hz = t.rate_hz;
  f.markers = markers;
  f.frames = std::move(t.frames);
  f.valid = std::move(t.valid);
  f.phones = std::move(t.phones);
  return f;
}

std::vector<double> WarpTimes(const std::vector<TimedLabel>& neutral,
                              const std::vector<TimedLabel>& expressive, double rate_hz,
                              int64_t frames, double neutral_duration_s,
                              double expressive_duration_s) {
  const auto a = Spoken(neutral), b = Spoken(expressive);
  // Phones paired by the longest common subsequence: the two readings may differ by a
  // pronunciation variant the aligner chose; the phones they share anchor the warp.
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> lcs(n + 1, std::vector<int>(m + 1, 0));
  for (size_t i = n; i-- > 0;) {
    for (size_t j = m; j-- > 0;) {
      lcs[i][j] = a[i]->label == b[j]->label ? lcs[i + 1][j + 1] + 1
                                             : std::max(lcs[i + 1][j], lcs[i][j + 1]);
    }
  }
  const size_t shared = static_cast<size_t>(lcs[0][0]);
  const size_t allowed = std::max<size_t>(2, std::max(n, m) / 10);  // unshared phones
  if (n == 0 || m == 0 || shared + allowed < std::max(n, m)) {
    throw Error("the phone sequences differ (" + std::to_string(shared) + " of " +
                std::to_string(std::max(n, m)) + " phones shared): not the same sentence?");
  }
  std::vector<std::pair<double, double>> anchors = {{0.0, 0.0}};
  for (size_t i = 0, j = 0; i < n && j < m;) {
    if (a[i]->label == b[j]->label) {
      anchors.emplace_back(a[i]->start_s, b[j]->start_s);
      anchors.emplace_back(a[i]->end_s, b[j]->end_s);
      ++i, ++j;
    } else if (lcs[i + 1][j] >= lcs[i][j + 1]) {
      ++i;
    } else {
      ++j;
    }
  }
  anchors.emplace_back(neutral_duration_s, expressive_duration_s);
  // Keep the anchors strictly increasing in both times (shared boundaries appear twice).
  std::vector<std::pair<double, double>> mono;
  for (const auto& p : anchors) {
    if (mono.empty() ||
        (p.first > mono.back().first + 1e-9 && p.second > mono.back().second + 1e-9)) {
      mono.push_back(p);
    }
  }
  std::vector<double> times(static_cast<size_t>(frames));
  for (int64_t f = 0; f < frames; ++f) {
    times[static_cast<size_t>(f)] = Interpolate(mono, static_cast<double>(f) / rate_hz);
  }
  return times;
}

namespace {

// An expressive take's PIEMS: its markers, time-warped onto its neutral reading, less the neutral
// markers; (3 x markers) x neutral frames, NaN where either frame is unknown.
struct Piems {
  const FaceTake* take;
  Eigen::MatrixXd d;
};

Eigen::MatrixXd PiemsOf(const FaceTake& t, const FaceTake& n, const std::vector<double>& warp) {
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(n.frames.rows(), n.frames.cols(), kNaN);
  for (Eigen::Index f = 0; f < n.frames.cols(); ++f) {
    if (!n.valid[static_cast<size_t>(f)]) continue;
    const double x = warp[static_cast<size_t>(f)] * t.rate_hz;
    if (x < 0 || x > static_cast<double>(t.frames.cols() - 1)) continue;
    const Eigen::Index a = static_cast<Eigen::Index>(std::floor(x));
    const Eigen::Index b = std::min<Eigen::Index>(a + 1, t.frames.cols() - 1);
    if (!t.valid[static_cast<size_t>(a)] || !t.valid[static_cast<size_t>(b)]) continue;
    const double w = x - static_cast<double>(a);
    d.col(f) = (1 - w) * t.frames.col(a) + w * t.frames.col(b) - n.frames.col(f);
  }
  return d;
}

// Every expressive take with a neutral take of its sentence, as PIEMS; the others in `skipped`
// with the reason. Throws when none matches.
std::vector<Piems> MatchExpressiveTakes(const std::vector<FaceTake>& takes,
                                        const std::map<std::string, const FaceTake*>& neutral,
                                        std::vector<std::string>& skipped) {
  std::vector<Piems> signals;
  for (const auto& t : takes) {
    if (t.expression == "neutral") continue;
    auto it = neutral.find(t.sentence);
    if (it == neutral.end()) {
      skipped.push_back(t.name + ": no neutral take of its sentence");
      continue;
    }
    const FaceTake& n = *it->second;
    if (t.markers != n.markers || t.rate_hz != n.rate_hz) {
      skipped.push_back(t.name + ": markers or frame rate differ from " + n.name);
      continue;
    }
    std::vector<double> warp;
    try {
      warp = WarpTimes(n.phones, t.phones, n.rate_hz, n.frames.cols(),
                       static_cast<double>(n.frames.cols()) / n.rate_hz,
                       static_cast<double>(t.frames.cols()) / t.rate_hz);
    } catch (const Error& e) {
      skipped.push_back(t.name + " against " + n.name + ": " + e.what());
      continue;
    }
    signals.push_back({&t, PiemsOf(t, n, warp)});
  }
  if (!signals.empty()) return signals;
  const size_t expressive =
      takes.size() -
      static_cast<size_t>(std::count_if(
          takes.begin(), takes.end(), [](const FaceTake& t) { return t.expression == "neutral"; }));
  std::string why =
      std::to_string(takes.size()) + " takes, " + std::to_string(expressive) + " expressive";
  if (expressive == 0)
    why += ": the expression space needs expressive takes beside the neutral ones";
  if (!skipped.empty()) why += "; " + skipped.front();
  throw Error("expression space: no expressive take could be matched (" + why + ")");
}

// The known frames of every signal side by side.
Eigen::MatrixXd PooledFrames(const std::vector<Piems>& signals) {
  Eigen::Index total = 0;
  for (const auto& s : signals) {
    for (Eigen::Index f = 0; f < s.d.cols(); ++f) total += s.d.col(f).allFinite();
  }
  Eigen::MatrixXd pooled(signals.front().d.rows(), total);
  Eigen::Index col = 0;
  for (const auto& s : signals) {
    for (Eigen::Index f = 0; f < s.d.cols(); ++f) {
      if (s.d.col(f).allFinite()) pooled.col(col++) = s.d.col(f);
    }
  }
  return pooled;
}

// A known frame in the first three dimensions of the space, with its expression and sentence.
struct SpaceFrame {
  Eigen::Vector3d c;
  int expression;
  const std::string* sentence;
};

// Each expression's mean and the pooled within-expression covariance, leaving out the frames
// of `leave_out` (null: none).
void ClassStats(const std::vector<SpaceFrame>& frames, size_t n_classes,
                const std::string* leave_out, std::vector<Eigen::Vector3d>& means,
                Eigen::Matrix3d& within) {
  means.assign(n_classes, Eigen::Vector3d::Zero());
  std::vector<int> counts(n_classes, 0);
  for (const auto& fr : frames) {
    if (leave_out && *fr.sentence == *leave_out) continue;
    means[fr.expression] += fr.c;
    counts[fr.expression]++;
  }
  for (size_t e = 0; e < n_classes; ++e) means[e] /= std::max(1, counts[e]);
  within.setZero();
  int n = 0;
  for (const auto& fr : frames) {
    if (leave_out && *fr.sentence == *leave_out) continue;
    const Eigen::Vector3d d = fr.c - means[fr.expression];
    within += d * d.transpose();
    ++n;
  }
  within /= std::max(1, n - 1);
}

// Separation: nearest expression mean, leave one sentence out (in the first 3 dimensions), and
// the Fisher ratio over all frames.
ExpressionSeparation Separation(const ExpressionSpace& space, const std::vector<Piems>& signals) {
  ExpressionSeparation sep;
  std::vector<std::string> names;
  for (const auto& [e, curves] : space.expressions) names.push_back(e);
  if (names.size() < 2) return sep;
  std::vector<SpaceFrame> frames;
  std::set<std::string> sentences;
  for (const auto& s : signals) {
    const int e =
        static_cast<int>(std::find(names.begin(), names.end(), s.take->expression) - names.begin());
    sentences.insert(s.take->sentence);
    for (Eigen::Index f = 0; f < s.d.cols(); ++f) {
      if (!s.d.col(f).allFinite()) continue;
      frames.push_back({space.pca.Project(s.d.col(f)).head<3>(), e, &s.take->sentence});
    }
  }
  int correct = 0, tested = 0;
  for (const auto& sentence : sentences) {
    std::vector<Eigen::Vector3d> means;
    Eigen::Matrix3d within;
    ClassStats(frames, names.size(), &sentence, means, within);
    const Eigen::Matrix3d inv = (within + 1e-9 * Eigen::Matrix3d::Identity()).inverse();
    for (const auto& fr : frames) {
      if (*fr.sentence != sentence) continue;
      int best = 0;
      double best_d = 1e300;
      for (size_t e = 0; e < names.size(); ++e) {
        const Eigen::Vector3d d = fr.c - means[e];
        const double dist = d.dot(inv * d);
        if (dist < best_d) best_d = dist, best = static_cast<int>(e);
      }
      correct += best == fr.expression;
      ++tested;
    }
  }
  sep.frame_accuracy = tested ? static_cast<double>(correct) / tested : 0;
  sep.sentences = static_cast<int>(sentences.size());
  std::vector<Eigen::Vector3d> means;
  Eigen::Matrix3d within;
  ClassStats(frames, names.size(), nullptr, means, within);
  Eigen::Vector3d grand = Eigen::Vector3d::Zero();
  for (const auto& fr : frames) grand += fr.c;
  grand /= std::max<size_t>(1, frames.size());
  double between = 0;
  for (const auto& fr : frames) between += (means[fr.expression] - grand).squaredNorm();
  between /= std::max<size_t>(1, frames.size() - 1);
  sep.fisher_ratio = within.trace() > 0 ? between / within.trace() : 0;
  for (size_t e = 0; e < names.size(); ++e) sep.means[names[e]] = means[e];
  return sep;
}

}  // namespace

ExpressionSpace LearnExpressionSpace(const std::vector<FaceTake>& takes,
                                     const ExpressionOptions& o) {
  ExpressionSpace space;
  std::map<std::string, const FaceTake*> neutral;
  for (const auto& t : takes) {
    if (t.expression == "neutral") neutral[t.sentence] = &t;
  }
  if (neutral.empty()) throw Error("expression space: no neutral takes");
  space.markers = neutral.begin()->second->markers;
  space.rate_hz = neutral.begin()->second->rate_hz;
  const std::vector<Piems> signals = MatchExpressiveTakes(takes, neutral, space.skipped);
  space.pca = EmPca(PooledFrames(signals), o.dimensions);
  for (const auto& s : signals) {
    ExpressionCurve c;
    c.take = s.take->name;
    c.coefficients = Eigen::MatrixXd::Constant(o.dimensions, s.d.cols(), kNaN);
    for (Eigen::Index f = 0; f < s.d.cols(); ++f) {
      if (s.d.col(f).allFinite()) c.coefficients.col(f) = space.pca.Project(s.d.col(f));
    }
    space.expressions[s.take->expression].push_back(std::move(c));
  }
  if (o.dimensions >= 3) space.separation = Separation(space, signals);
  return space;
}

void ExpressionSpace::Write(const std::filesystem::path& path) const {
  nlohmann::ordered_json j;
  j["format"] = "facemo-expression-space";
  j["version"] = 1;
  j["markers"] = markers;
  j["rate_hz"] = rate_hz;
  j["pca"] = PcaToJson(pca);
  nlohmann::ordered_json ex = nlohmann::ordered_json::object();
  for (const auto& [name, curves] : expressions) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const auto& c : curves) {
      nlohmann::ordered_json frames = nlohmann::ordered_json::array();
      for (Eigen::Index f = 0; f < c.coefficients.cols(); ++f) {
        if (!c.coefficients.col(f).allFinite()) {
          frames.push_back(nullptr);  // unknown frame
        } else {
          frames.push_back(VectorToJson(c.coefficients.col(f)));
        }
      }
      a.push_back({{"take", c.take}, {"frames", frames}});
    }
    ex[name] = a;
  }
  j["expressions"] = ex;
  nlohmann::ordered_json sep;
  sep["frame_accuracy"] = separation.frame_accuracy;
  sep["fisher_ratio"] = separation.fisher_ratio;
  sep["sentences"] = separation.sentences;
  nlohmann::ordered_json means = nlohmann::ordered_json::object();
  for (const auto& [name, m] : separation.means) means[name] = VectorToJson(m);
  sep["means"] = means;
  j["separation"] = sep;
  j["skipped"] = skipped;
  WriteTextFileAtomically(path, j.dump() + "\n");
}

ExpressionSpace ExpressionSpace::Read(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

ExpressionSpace ExpressionSpace::FromJson(const nlohmann::json& j, const std::string& source) {
  const std::filesystem::path path = source;
  return WithJsonErrors(path, [&] {
    JsonFields f(j, path.string());
    f.CheckVersion("facemo-expression-space", 1);
    return WithContext(path.string(), [&] {
      ExpressionSpace s;
      for (const auto& m : f.Array("markers")) s.markers.push_back(m.get<std::string>());
      s.rate_hz = f.Number("rate_hz");
      if (!(s.rate_hz > 0 && s.rate_hz < 100000)) {
        ThrowFieldError(path.string(), "rate_hz", "a frame rate", std::to_string(s.rate_hz));
      }
      const Eigen::Index d = static_cast<Eigen::Index>(3 * s.markers.size());
      s.pca = PcaFromJson(f.Object("pca").json(), path.string(), d);
      const Eigen::Index k = s.pca.components.cols();
      for (const auto& [name, curves] : f.Object("expressions").json().items()) {
        for (const auto& c : curves) {
          ExpressionCurve curve;
          curve.take = c.at("take").get<std::string>();
          const auto& frames = c.at("frames");
          curve.coefficients =
              Eigen::MatrixXd::Constant(k, static_cast<Eigen::Index>(frames.size()), kNaN);
          for (size_t i = 0; i < frames.size(); ++i) {
            if (frames[i].is_null()) continue;
            curve.coefficients.col(static_cast<Eigen::Index>(i)) =
                VectorFromJson(frames[i], path.string(), "expressions." + name, k);
          }
          s.expressions[name].push_back(std::move(curve));
        }
      }
      if (j.contains("separation")) {
        const JsonFields sep = f.Object("separation");
        s.separation.frame_accuracy = sep.Number("frame_accuracy", 0);
        s.separation.fisher_ratio = sep.Number("fisher_ratio", 0);
      }
      return s;
    });
  });
}

}  // namespace facemo::learn
