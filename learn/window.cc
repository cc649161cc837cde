#include "learn/window.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/visemes.h"
#include "learn/model_json.h"
#include "learn/trajectory.h"

namespace facemo::learn {
namespace {

std::string ClassFeature(const std::string& phone) {
  static const VisemeTable table = DefaultVisemeTable();
  const std::string c = table.ClassOf(phone);
  return "=" + (c.empty() ? phone : c);
}

// The window's features at time t: (feature index, share) pairs, the shares of each slot summing
// to 1 per kind (phone, class); time outside the phones counts as "sil".
class Featurizer {
 public:
  Featurizer(const std::vector<std::string>& vocabulary, const WindowOptions& o)
      : o_(o), size_(static_cast<int>(vocabulary.size())) {
    for (size_t i = 0; i < vocabulary.size(); ++i) index_[vocabulary[i]] = static_cast<int>(i);
  }
  void Prepare(const std::vector<TimedLabel>& phones) {
    phones_ = &phones;
    ids_.clear();
    for (const auto& p : phones) {
      const std::string l = TrajectoryPhone(p.label);
      ids_.push_back({Find(l), Find(ClassFeature(l))});
    }
    silence_ = {Find("sil"), Find(ClassFeature("sil"))};
  }
  void At(double t, std::vector<std::pair<int, double>>* out) const {
    out->clear();
    const auto& ph = *phones_;
    const double h = o_.step_s;
    for (int slot = 0; slot < 2 * o_.half_width + 1; ++slot) {
      const double lo = t + (slot - o_.half_width) * h - h / 2, hi = lo + h;
      const int base = slot * size_;
      double covered = 0;
      // The phones overlapping [lo, hi): from the first that ends after lo.
      auto it = std::upper_bound(ph.begin(), ph.end(), lo,
                                 [](double v, const TimedLabel& p) { return v < p.end_s; });
      for (; it != ph.end() && it->start_s < hi; ++it) {
        const double share = (std::min(hi, it->end_s) - std::max(lo, it->start_s)) / h;
        if (!(share > 0)) continue;
        Add(base, ids_[static_cast<size_t>(it - ph.begin())], share, out);
        covered += share;
      }
      if (covered < 1 - 1e-9) Add(base, silence_, 1 - covered, out);
    }
    // The phone at t, by which part of it t is in.
    if (o_.phone_parts > 0) {
      auto it = std::upper_bound(ph.begin(), ph.end(), t,
                                 [](double v, const TimedLabel& p) { return v < p.end_s; });
      const int slots = 2 * o_.half_width + 1;
      if (it == ph.end() || it->start_s > t) {
        Add(slots * size_, silence_, 1.0, out);
      } else {
        const double u = (t - it->start_s) / std::max(it->end_s - it->start_s, 1e-9);
        const int part = std::clamp(static_cast<int>(u * o_.phone_parts), 0, o_.phone_parts - 1);
        Add((slots + part) * size_, ids_[static_cast<size_t>(it - ph.begin())], 1.0, out);
      }
    }
  }

 private:
  int Find(const std::string& key) const {
    const auto it = index_.find(key);
    return it == index_.end() ? -1 : it->second;
  }
  static void Add(int base, const std::pair<int, int>& ids, double share,
                  std::vector<std::pair<int, double>>* out) {
    if (ids.first >= 0) out->emplace_back(base + ids.first, share);
    if (ids.second >= 0) out->emplace_back(base + ids.second, share);
  }
  const WindowOptions& o_;
  int size_;
  std::map<std::string, int> index_;
  const std::vector<TimedLabel>* phones_ = nullptr;
  std::vector<std::pair<int, int>> ids_;
  std::pair<int, int> silence_;
};

}  // namespace

void WindowOptions::Check() const {
  if (!(step_s >= 0.001 && step_s <= 1))
    ThrowFieldError("window options", "step_s", "0.001..1 s", std::to_string(step_s));
  if (half_width < 0 || half_width > 100)
    ThrowFieldError("window options", "half_width", "0..100 slots", std::to_string(half_width));
  if (phone_parts < 0 || phone_parts > 10)
    ThrowFieldError("window options", "phone_parts", "0..10", std::to_string(phone_parts));
  if (!(ridge > 0 && ridge <= 1e9))
    ThrowFieldError("window options", "ridge", "in (0, 1e9]", std::to_string(ridge));
}

std::vector<WindowModel> LearnWindowModels(const std::vector<LipTake>& takes,
                                           const WindowOptions& options,
                                           const std::vector<double>& ridges) {
  if (takes.empty()) throw Error("window model: no takes to learn from");
  WindowModel m;
  m.options = options;
  m.dimensions = static_cast<int>(takes.front().frames.rows());
  const Eigen::Index d = m.dimensions;
  // 1. The vocabulary: every training phone and its class, and the pause.
  std::map<std::string, int> seen;
  for (const auto& t : takes) {
    if (t.frames.rows() != d)
      throw Error("window model: take " + t.name + " has " + std::to_string(t.frames.rows()) +
                  " coordinates, the first take " + std::to_string(d));
    for (const auto& p : t.phones) {
      const std::string l = TrajectoryPhone(p.label);
      seen[l], seen[ClassFeature(l)];
    }
  }
  seen["sil"], seen[ClassFeature("sil")];
  for (const auto& [key, unused] : seen) m.vocabulary.push_back(key);
  // 2. The mean frame, and the normal equations over frames inside the phones (with an
  // intercept column, not penalised).
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(d);
  double count = 0;
  for (const auto& t : takes)
    for (Eigen::Index f = 0; f < t.frames.cols(); ++f)
      if (t.valid[static_cast<size_t>(f)]) sum += t.frames.col(f), ++count;
  if (count < 1) throw Error("window model: no valid frames to learn from");
  m.mean = sum / count;
  const Eigen::Index features = static_cast<Eigen::Index>(m.vocabulary.size()) * m.Blocks();
  const Eigen::Index n = features + 1;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n), b = Eigen::MatrixXd::Zero(n, d);
  Featurizer features_of(m.vocabulary, m.options);
  std::vector<std::pair<int, double>> x;
  int used = 0;
  for (const auto& t : takes) {
    if (t.phones.empty()) continue;
    features_of.Prepare(t.phones);
    for (Eigen::Index f = 0; f < t.frames.cols(); ++f) {
      const double time = f / t.rate_hz;
      if (!t.valid[static_cast<size_t>(f)] || time < t.phones.front().start_s ||
          time > t.phones.back().end_s)
        continue;
      features_of.At(time, &x);
      x.emplace_back(static_cast<int>(features), 1.0);
      const Eigen::VectorXd y = t.frames.col(f) - m.mean;
      for (const auto& [i, u] : x) {
        b.row(i) += u * y.transpose();
        for (const auto& [j, v] : x) a(i, j) += u * v;
      }
      ++used;
    }
  }
  if (used == 0) throw Error("window model: no valid frame lies inside the takes' phones");
  m.takes = static_cast<int>(takes.size());
  m.frames = used;
  // 3. One solve per ridge.
  std::vector<WindowModel> out;
  for (double ridge : ridges) {
    WindowModel r = m;
    r.options.ridge = ridge;
    r.options.Check();
    Eigen::MatrixXd ar = a;
    ar.diagonal().head(features).array() += ridge;
    ar(features, features) += 1e-9;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(ar);
    if (ldlt.info() != Eigen::Success)
      throw Error("window model: the normal equations are singular");
    const Eigen::MatrixXd w = ldlt.solve(b);
    r.weights = w.topRows(features);
    r.mean += w.row(features).transpose();  // the intercept folded into the mean
    out.push_back(std::move(r));
  }
  return out;
}

WindowModel LearnWindowModel(const std::vector<LipTake>& takes, const WindowOptions& options) {
  options.Check();
  return LearnWindowModels(takes, options, {options.ridge}).front();
}

Eigen::MatrixXd WindowModel::Synthesize(const std::vector<TimedLabel>& phones,
                                        const std::vector<double>& times) const {
  Eigen::MatrixXd out(dimensions, static_cast<Eigen::Index>(times.size()));
  Featurizer features_of(vocabulary, options);
  features_of.Prepare(phones);
  std::vector<std::pair<int, double>> x;
  const Eigen::MatrixXd by_feature = weights.transpose();  // a feature's weights contiguous
  for (size_t f = 0; f < times.size(); ++f) {
    auto v = out.col(static_cast<Eigen::Index>(f));
    v = mean;
    if (phones.empty()) continue;
    features_of.At(times[f], &x);
    for (const auto& [i, u] : x) v += u * by_feature.col(i);
  }
  return out;
}

nlohmann::json WindowModel::ToJson() const {
  nlohmann::json w = nlohmann::json::array();
  for (Eigen::Index r = 0; r < weights.rows(); ++r)
    w.push_back(nlohmann::json(VectorToJson(weights.row(r).transpose())));
  return {{"step_s", options.step_s},
          {"half_width", options.half_width},
          {"phone_parts", options.phone_parts},
          {"ridge", options.ridge},
          {"dimensions", dimensions},
          {"mean_mm", VectorToJson(mean)},
          {"vocabulary", vocabulary},
          {"weights", w},
          {"takes", takes},
          {"frames", frames}};
}

WindowModel WindowModel::FromJson(const nlohmann::json& j, const std::string& source) {
  return WithJsonErrors(source, [&] {
    const JsonFields f(j, source);
    WindowModel m;
    m.options.step_s = f.Number("step_s");
    m.options.half_width = static_cast<int>(f.Integer("half_width"));
    m.options.phone_parts = static_cast<int>(f.Integer("phone_parts"));
    m.options.ridge = f.Number("ridge");
    WithContext(source, [&] { m.options.Check(); });
    m.dimensions = static_cast<int>(f.Integer("dimensions"));
    if (m.dimensions < 1 || m.dimensions > 3000)
      ThrowFieldError(source, "dimensions", "1..3000", std::to_string(m.dimensions));
    const Eigen::Index d = m.dimensions;
    m.mean = VectorFromJson(f.Array("mean_mm"), source, "mean_mm", d);
    const auto& vocab = f.Array("vocabulary");
    if (vocab.empty() || vocab.size() > 10000)
      ThrowFieldError(source, "vocabulary", "1..10000 labels", std::to_string(vocab.size()));
    for (const auto& v : vocab) {
      if (!v.is_string()) ThrowFieldError(source, "vocabulary", "labels (strings)", v.dump());
      m.vocabulary.push_back(v.get<std::string>());
    }
    const auto& w = f.Array("weights");
    const size_t rows = m.vocabulary.size() * static_cast<size_t>(m.Blocks());
    if (w.size() != rows)
      ThrowFieldError(source, "weights", std::to_string(rows) + " rows (slots x vocabulary)",
                      std::to_string(w.size()));
    m.weights.resize(static_cast<Eigen::Index>(rows), d);
    for (size_t r = 0; r < rows; ++r)
      m.weights.row(static_cast<Eigen::Index>(r)) =
          VectorFromJson(w[r], source, "weights", d).transpose();
    m.takes = static_cast<int>(f.Integer("takes", 0));
    m.frames = static_cast<int>(f.Integer("frames", 0));
    return m;
  });
}

}  // namespace facemo::learn
