#include "learn/coarticulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/nnls.h"
#include "core/take.h"
#include "learn/model_json.h"

namespace facemo::learn {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Join(const std::vector<std::string>& phones) {
  std::string key;
  for (const auto& p : phones) key += (key.empty() ? "" : " ") + p;
  return key;
}

double Poly(const Eigen::VectorXd& c, double t) {
  double v = 0;
  for (Eigen::Index i = c.size() - 1; i >= 0; --i) v = v * t + c(i);
  return v;
}

// Coefficients at a fractional frame position, linearly interpolated; NaN if a neighbour is
// missing or the position is outside the take.
Eigen::VectorXd At(const Eigen::MatrixXd& coeff, double frame) {
  const Eigen::Index n = coeff.cols();
  if (frame < 0 || frame > static_cast<double>(n - 1)) {
    return Eigen::VectorXd::Constant(coeff.rows(), kNaN);
  }
  const Eigen::Index a = static_cast<Eigen::Index>(std::floor(frame));
  const Eigen::Index b = std::min(a + 1, n - 1);
  const double f = frame - static_cast<double>(a);
  return (1 - f) * coeff.col(a) + f * coeff.col(b);
}

// One recorded segment of a diphone or triphone: (t_j, W_j) for each of its frames.
struct Instance {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> w;
  double frame_sq = 0;  // squared residual of the NNLS mixes
  int frames = 0;
};

struct Collected {
  std::vector<std::string> phones;
  std::vector<Instance> instances;
};

// Ridge polynomial fit of y(t): (V^T V + lambda I)^-1 V^T y.
Eigen::VectorXd FitPoly(const std::vector<double>& t, const std::vector<double>& y, int degree,
                        double lambda) {
  const Eigen::Index m = degree + 1;
  Eigen::MatrixXd vtv = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd vty = Eigen::VectorXd::Zero(m);
  std::vector<double> pow(m);
  for (size_t i = 0; i < t.size(); ++i) {
    pow[0] = 1;
    for (Eigen::Index k = 1; k < m; ++k) pow[k] = pow[k - 1] * t[i];
    for (Eigen::Index r = 0; r < m; ++r) {
      vty(r) += pow[r] * y[i];
      for (Eigen::Index c = 0; c < m; ++c) vtv(r, c) += pow[r] * pow[c];
    }
  }
  vtv += (lambda + 1e-12) * Eigen::MatrixXd::Identity(m, m);  // 1e-12: rank-deficient sets
  return vtv.ldlt().solve(vty);
}

// Fits one model's curves on a subset of its instances; returns the squared error and the
// squared-coefficient norm summed over positions.
struct FitResult {
  std::vector<Eigen::VectorXd> coefficients;
  double sq_error = 0, coef_norm = 0;
  int points = 0;
};
FitResult FitCurves(const Collected& c, const std::vector<size_t>& use, int degree, double lambda) {
  const size_t positions = c.phones.size();
  FitResult r;
  std::vector<double> t;
  std::vector<std::vector<double>> y(positions);
  for (size_t i : use) {
    const auto& inst = c.instances[i];
    for (size_t j = 0; j < inst.t.size(); ++j) {
      t.push_back(inst.t[j]);
      for (size_t p = 0; p < positions; ++p)
        y[p].push_back(inst.w[j](static_cast<Eigen::Index>(p)));
    }
  }
  r.points = static_cast<int>(t.size());
  for (size_t p = 0; p < positions; ++p) {
    Eigen::VectorXd coef = FitPoly(t, y[p], degree, lambda);
    for (size_t i = 0; i < t.size(); ++i) r.sq_error += std::pow(Poly(coef, t[i]) - y[p][i], 2);
    r.coef_norm += coef.squaredNorm();
    r.coefficients.push_back(std::move(coef));
  }
  return r;
}

double HeldOutError(const Collected& c, const std::vector<Eigen::VectorXd>& coef,
                    const std::vector<size_t>& test) {
  double e = 0;
  for (size_t i : test) {
    const auto& inst = c.instances[i];
    for (size_t j = 0; j < inst.t.size(); ++j) {
      for (size_t p = 0; p < coef.size(); ++p) {
        e += std::pow(Poly(coef[p], inst.t[j]) - inst.w[j](static_cast<Eigen::Index>(p)), 2);
      }
    }
  }
  return e;
}

}  // namespace

double CurveModel::Weight(int position, double time) const {
  return Poly(coefficients.at(static_cast<size_t>(position)), time);
}

double RationalBlend(double t, double lambda, int n) {
  t = std::clamp(t, 0.0, 1.0);
  const double a = lambda * std::pow(1 - t, n + 1);
  const double b = (1 - lambda) * std::pow(t, n + 1);
  return a + b > 0 ? a / (a + b) : 0.5;
}

ProjectedTake Project(const Pca& pca, const LipTake& take) {
  ProjectedTake p;
  const Eigen::Index n = take.frames.cols();
  p.coefficients = pca.components.transpose() * (take.frames.colwise() - pca.mean);
  for (Eigen::Index f = 0; f < n; ++f) {
    if (!take.valid[static_cast<size_t>(f)]) p.coefficients.col(f).setConstant(kNaN);
  }
  for (const auto& ph : take.phones) {
    const double mid = (ph.start_s + ph.end_s) / 2;
    p.phone_middles_s.push_back(mid);
    p.phone_samples.push_back(At(p.coefficients, mid * take.rate_hz));
  }
  return p;
}

namespace {

// Step 1: EM-PCA over every valid frame of every take.
void LearnPca(const std::vector<LipTake>& takes, const CoartOptions& o,
              CoarticulationModel& model) {
  Eigen::Index total = 0;
  for (const auto& t : takes) total += std::count(t.valid.begin(), t.valid.end(), true);
  const Eigen::Index d = takes.front().frames.rows();
  Eigen::MatrixXd data(d, total);
  Eigen::Index col = 0;
  for (const auto& t : takes) {
    if (t.frames.rows() != d) throw Error(t.name + ": a different number of lip markers");
    for (Eigen::Index f = 0; f < t.frames.cols(); ++f) {
      if (t.valid[static_cast<size_t>(f)]) data.col(col++) = t.frames.col(f);
    }
  }
  model.pca = EmPca(data, o.dimensions);
  model.neutral_takes = static_cast<int>(takes.size());
  model.frames = static_cast<int>(total);
}

// One diphone (len 2) or triphone (len 3) instance from phone i of a projected take: the NNLS
// weights of every frame between the first and the last phone's middles (Eq. 1-2 / 5-6); nullopt
// when a phone has no sample or the span is empty.
std::optional<Instance> CollectInstance(const LipTake& t, const ProjectedTake& p, size_t i,
                                        size_t len, int dimensions) {
  for (size_t k = 0; k < len; ++k)
    if (!p.phone_samples[i + k].allFinite()) return std::nullopt;
  const double ts = p.phone_middles_s[i], te = p.phone_middles_s[i + len - 1];
  if (!(te > ts)) return std::nullopt;
  Eigen::MatrixXd a(dimensions, static_cast<Eigen::Index>(len));
  for (size_t k = 0; k < len; ++k) a.col(static_cast<Eigen::Index>(k)) = p.phone_samples[i + k];
  Instance inst;
  const int64_t f0 = static_cast<int64_t>(std::ceil(ts * t.rate_hz - 1e-9));
  const int64_t f1 = static_cast<int64_t>(std::floor(te * t.rate_hz + 1e-9));
  for (int64_t f = std::max<int64_t>(f0, 0); f <= f1 && f < p.coefficients.cols(); ++f) {
    const Eigen::VectorXd x = p.coefficients.col(f);
    if (!x.allFinite()) continue;
    const Eigen::VectorXd w = Nnls(a, x);                                     // Eq. 2 / Eq. 6
    inst.t.push_back((static_cast<double>(f) / t.rate_hz - ts) / (te - ts));  // Eq. 1 / 5
    inst.w.push_back(w);
    inst.frame_sq += (a * w - x).squaredNorm();
    ++inst.frames;
  }
  if (inst.t.empty()) return std::nullopt;
  return inst;
}

// Step 2: the phoneme samples (into the model) and the diphone / triphone instances.
void CollectInstances(const std::vector<LipTake>& takes, const CoartOptions& o,
                      CoarticulationModel& model, std::map<std::string, Collected>& di,
                      std::map<std::string, Collected>& tri) {
  std::map<std::string, std::pair<Eigen::VectorXd, int>> sample_sum;
  for (const auto& t : takes) {
    const ProjectedTake p = Project(model.pca, t);
    const size_t n = t.phones.size();
    for (size_t i = 0; i < n; ++i) {
      if (!p.phone_samples[i].allFinite()) continue;
      auto& s = sample_sum[t.phones[i].label];
      if (s.second == 0) s.first = Eigen::VectorXd::Zero(o.dimensions);
      s.first += p.phone_samples[i];
      s.second += 1;
    }
    for (size_t len = 2; len <= 3; ++len) {
      for (size_t i = 0; i + len <= n; ++i) {
        auto inst = CollectInstance(t, p, i, len, o.dimensions);
        if (!inst) continue;
        std::vector<std::string> phones;
        for (size_t k = 0; k < len; ++k) phones.push_back(t.phones[i + k].label);
        auto& c = (len == 2 ? di : tri)[Join(phones)];
        c.phones = phones;
        c.instances.push_back(std::move(*inst));
      }
    }
  }
  for (auto& [phone, s] : sample_sum) model.samples[phone] = {s.first / s.second, s.second};
}

// Step 3: degree and lambda. Eq. 7-9's cost on the training data for every (n, lambda), and the
// held-out error of a k-fold split of each model's instances; cross-validation decides only when
// enough models were seen more than once.
void SelectDegreeAndLambda(const std::vector<const Collected*>& all, const CoartOptions& o,
                           DegreeSelection& sel) {
  sel.degrees = o.degrees;
  sel.lambdas = o.lambdas;
  sel.cost.assign(o.lambdas.size(), std::vector<double>(o.degrees.size(), 0.0));
  sel.cv_error.assign(o.lambdas.size(), std::vector<double>(o.degrees.size(), 0.0));
  for (size_t li = 0; li < o.lambdas.size(); ++li) {
    for (size_t di_ = 0; di_ < o.degrees.size(); ++di_) {
      double cost = 0, cv = 0;
      for (const Collected* c : all) {
        std::vector<size_t> every(c->instances.size());
        for (size_t i = 0; i < every.size(); ++i) every[i] = i;
        const FitResult f = FitCurves(*c, every, o.degrees[di_], o.lambdas[li]);
        cost += f.sq_error + o.lambdas[li] * f.coef_norm;
        const size_t folds = std::min<size_t>(static_cast<size_t>(o.folds), every.size());
        if (folds < 2) continue;
        for (size_t fold = 0; fold < folds; ++fold) {
          std::vector<size_t> train, test;
          for (size_t i : every) (i % folds == fold ? test : train).push_back(i);
          const FitResult g = FitCurves(*c, train, o.degrees[di_], o.lambdas[li]);
          cv += HeldOutError(*c, g.coefficients, test);
        }
      }
      sel.cost[li][di_] = cost;
      sel.cv_error[li][di_] = cv;
    }
  }
  size_t best_l = 0, best_d = 0;
  for (size_t li = 0; li < o.lambdas.size(); ++li) {
    for (size_t di_ = 0; di_ < o.degrees.size(); ++di_) {
      if (sel.cv_error[li][di_] < sel.cv_error[best_l][best_d]) best_l = li, best_d = di_;
    }
  }
  constexpr int kMinCrossValidated = 10;
  int repeated = 0;
  for (const Collected* c : all) repeated += c->instances.size() >= 2;
  const bool any_cv = repeated >= kMinCrossValidated;
  if (o.degree > 0) {
    sel.chosen_degree = o.degree;
    sel.rule = "given";
  } else if (any_cv) {
    sel.chosen_degree = o.degrees[best_d];
    sel.rule = "least cross-validated weight error";
  } else {
    sel.chosen_degree = 3;
    sel.rule = "only " + std::to_string(repeated) +
               " diphones or triphones seen twice, too few to cross-validate: the paper's n = 3";
  }
  if (o.lambda >= 0) {
    sel.chosen_lambda = o.lambda;
  } else {
    sel.chosen_lambda = any_cv ? o.lambdas[best_l] : o.lambdas.back();
  }
}

// Step 4: the final curves of every model, from all its instances.
void FitFinalCurves(const std::map<std::string, Collected>& in, const DegreeSelection& sel,
                    std::map<std::string, CurveModel>& out) {
  for (const auto& [key, c] : in) {
    std::vector<size_t> every(c.instances.size());
    for (size_t i = 0; i < every.size(); ++i) every[i] = i;
    const FitResult f = FitCurves(c, every, sel.chosen_degree, sel.chosen_lambda);
    CurveModel m;
    m.phones = c.phones;
    m.instances = static_cast<int>(c.instances.size());
    m.points = f.points;
    m.coefficients = f.coefficients;
    m.weight_rmse = f.points ? std::sqrt(f.sq_error / (f.points * c.phones.size())) : 0;
    double frame_sq = 0;
    int frames = 0;
    for (const auto& inst : c.instances) {
      frame_sq += inst.frame_sq;
      frames += inst.frames;
      m.t.insert(m.t.end(), inst.t.begin(), inst.t.end());
      m.weights.insert(m.weights.end(), inst.w.begin(), inst.w.end());
    }
    m.frame_rmse = frames ? std::sqrt(frame_sq / frames) : 0;
    out[key] = std::move(m);
  }
}

}  // namespace

CoarticulationModel LearnCoarticulation(const std::vector<LipTake>& takes, const CoartOptions& o) {
  if (takes.empty()) throw Error("co-articulation: no neutral takes to learn from");
  CoarticulationModel model;
  LearnPca(takes, o, model);
  std::map<std::string, Collected> di, tri;
  CollectInstances(takes, o, model, di, tri);
  std::vector<const Collected*> all;
  for (const auto& [k, c] : di) all.push_back(&c);
  for (const auto& [k, c] : tri) all.push_back(&c);
  SelectDegreeAndLambda(all, o, model.selection);
  FitFinalCurves(di, model.selection, model.diphones);
  FitFinalCurves(tri, model.selection, model.triphones);
  return model;
}

Eigen::MatrixXd CoarticulationModel::Synthesize(const std::vector<TimedLabel>& phones,
                                                const std::vector<Eigen::VectorXd>& keys,
                                                const std::vector<double>& times,
                                                SynthesisStats* stats) const {
  // Keys of any dimension: PCA coefficients, or whole marker configurations (offsets).
  const Eigen::Index dims = keys.empty() ? pca.components.cols() : keys.front().size();
  const size_t n = phones.size();
  if (keys.size() != n) throw Error("synthesis: one key shape per phone expected");
  Eigen::MatrixXd out =
      Eigen::MatrixXd::Constant(dims, static_cast<Eigen::Index>(times.size()), kNaN);
  if (n == 0) return out;
  std::vector<double> mid(n);
  for (size_t i = 0; i < n; ++i) mid[i] = (phones[i].start_s + phones[i].end_s) / 2;
  auto frames_in = [&](double a, double b, const auto& fn) {
    for (size_t k = 0; k < times.size(); ++k) {
      if (times[k] >= a && times[k] <= b) fn(k, b > a ? (times[k] - a) / (b - a) : 0.0);
    }
  };
  SynthesisStats local;
  auto diphone = [&](size_t i) {
    auto it = diphones.find(phones[i].label + " " + phones[i + 1].label);
    if (it != diphones.end() && it->second.instances < min_instances_diphone) it = diphones.end();
    frames_in(mid[i], mid[i + 1], [&](size_t k, double t) {
      if (it != diphones.end()) {
        out.col(static_cast<Eigen::Index>(k)) =
            it->second.Weight(0, t) * keys[i] + it->second.Weight(1, t) * keys[i + 1];
      } else {
        const double w = (1 - std::cos(M_PI * t)) / 2;
        out.col(static_cast<Eigen::Index>(k)) = (1 - w) * keys[i] + w * keys[i + 1];
      }
    });
    ++(it != diphones.end() ? local.diphones : local.cosine);
  };
  // Algorithm 1.
  bool prev_triphone = false;
  for (size_t i = 0; i + 1 < n;) {
    const CurveModel* tri = nullptr;
    if (i + 2 < n) {
      auto it =
          triphones.find(phones[i].label + " " + phones[i + 1].label + " " + phones[i + 2].label);
      if (it != triphones.end() && it->second.instances >= min_instances_triphone) {
        tri = &it->second;
      }
    }
    if (tri != nullptr) {
      frames_in(mid[i], mid[i + 2], [&](size_t k, double t) {
        const Eigen::VectorXd v = tri->Weight(0, t) * keys[i] + tri->Weight(1, t) * keys[i + 1] +
                                  tri->Weight(2, t) * keys[i + 2];
        auto c = out.col(static_cast<Eigen::Index>(k));
        if (prev_triphone && times[k] <= mid[i + 1] && c.allFinite()) {
          // catBlend over the overlap shared with the previous triphone (Eq. 10).
          const double b =
              RationalBlend((times[k] - mid[i]) / (mid[i + 1] - mid[i]), blend_lambda, blend_n);
          c = b * c + (1 - b) * v;
        } else {
          c = v;
        }
      });
      ++local.triphones;
      prev_triphone = true;
    } else {
      if (prev_triphone) {
        prev_triphone = false;  // Pi -> Pi+1 is covered by the previous triphone
      } else {
        diphone(i);
      }
    }
    ++i;
  }
  for (size_t k = 0; k < times.size(); ++k) {
    if (times[k] < mid.front()) out.col(static_cast<Eigen::Index>(k)) = keys.front();
    if (times[k] > mid.back()) out.col(static_cast<Eigen::Index>(k)) = keys.back();
  }
  if (stats) *stats = local;
  return out;
}

ReconstructionError EvaluateReconstruction(const CoarticulationModel& model,
                                           const std::vector<LipTake>& takes) {
  ReconstructionError e;
  double sq[6] = {0, 0, 0, 0, 0, 0};
  int64_t marker_samples = 0;
  for (const auto& t : takes) {
    const ProjectedTake p = Project(model.pca, t);
    std::vector<TimedLabel> phones;
    std::vector<Eigen::VectorXd> keys;
    for (size_t i = 0; i < t.phones.size(); ++i) {
      if (!p.phone_samples[i].allFinite()) continue;
      phones.push_back(t.phones[i]);
      keys.push_back(p.phone_samples[i]);
    }
    if (phones.size() < 2) continue;
    const double a = (phones.front().start_s + phones.front().end_s) / 2;
    const double b = (phones.back().start_s + phones.back().end_s) / 2;
    std::vector<double> times;
    std::vector<Eigen::Index> cols;
    for (Eigen::Index f = 0; f < p.coefficients.cols(); ++f) {
      const double tf = static_cast<double>(f) / t.rate_hz;
      if (tf >= a && tf <= b && p.coefficients.col(f).allFinite()) {
        times.push_back(tf);
        cols.push_back(f);
      }
    }
    SynthesisStats stats;
    const Eigen::MatrixXd learned = model.Synthesize(phones, keys, times, &stats);
    e.stats.triphones += stats.triphones;
    e.stats.diphones += stats.diphones;
    e.stats.cosine += stats.cosine;
    size_t seg = 0;
    for (size_t k = 0; k < times.size(); ++k) {
      while (seg + 2 < phones.size() &&
             times[k] > (phones[seg + 1].start_s + phones[seg + 1].end_s) / 2) {
        ++seg;
      }
      const double m0 = (phones[seg].start_s + phones[seg].end_s) / 2;
      const double m1 = (phones[seg + 1].start_s + phones[seg + 1].end_s) / 2;
      const double u = std::clamp((times[k] - m0) / (m1 - m0), 0.0, 1.0);
      const double w = (1 - std::cos(M_PI * u)) / 2;
      const Eigen::VectorXd lin = (1 - u) * keys[seg] + u * keys[seg + 1];
      const Eigen::VectorXd cos = (1 - w) * keys[seg] + w * keys[seg + 1];
      const Eigen::VectorXd rec = p.coefficients.col(cols[k]);
      const Eigen::VectorXd syn = learned.col(static_cast<Eigen::Index>(k));
      sq[0] += (syn - rec).squaredNorm();
      sq[1] += (lin - rec).squaredNorm();
      sq[2] += (cos - rec).squaredNorm();
      // Marker positions: each reconstruction against the recorded frame itself.
      const Eigen::VectorXd x = t.frames.col(cols[k]);
      const Eigen::VectorXd c[3] = {model.pca.Reconstruct(syn), model.pca.Reconstruct(lin),
                                    model.pca.Reconstruct(cos)};
      for (int m = 0; m < 3; ++m) sq[3 + m] += (c[m] - x).squaredNorm();
      marker_samples += x.size() / 3;
      ++e.frames;
    }
  }
  if (e.frames > 0) {
    e.learned_coeff = std::sqrt(sq[0] / e.frames);
    e.linear_coeff = std::sqrt(sq[1] / e.frames);
    e.cosine_coeff = std::sqrt(sq[2] / e.frames);
    e.learned_mm = std::sqrt(sq[3] / marker_samples);
    e.linear_mm = std::sqrt(sq[4] / marker_samples);
    e.cosine_mm = std::sqrt(sq[5] / marker_samples);
  }
  return e;
}

void CoarticulationModel::Write(const std::filesystem::path& path) const {
  WriteTextFileAtomically(path, ToJson().dump(1) + "\n");
}

nlohmann::ordered_json CoarticulationModel::ToJson() const {
  nlohmann::ordered_json j;
  j["format"] = "facemo-coart-model";
  j["version"] = 1;
  j["lip_markers"] = lip_markers;
  j["neutral_takes"] = neutral_takes;
  j["frames"] = frames;
  j["pca"] = PcaToJson(pca);
  j["degree"] = selection.chosen_degree;
  j["lambda"] = selection.chosen_lambda;
  j["blend"] = {{"lambda", blend_lambda}, {"n", blend_n}};
  j["min_instances"] = {{"diphone", min_instances_diphone}, {"triphone", min_instances_triphone}};
  nlohmann::ordered_json s = nlohmann::ordered_json::object();
  for (const auto& [phone, sample] : samples) {
    s[phone] = {{"mean", VectorToJson(sample.mean)}, {"count", sample.count}};
  }
  j["phone_samples"] = s;
  auto models = [](const std::map<std::string, CurveModel>& m) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const auto& [key, c] : m) {
      nlohmann::ordered_json cj;
      cj["phones"] = c.phones;
      cj["instances"] = c.instances;
      cj["points"] = c.points;
      cj["weight_rmse"] = c.weight_rmse;
      cj["frame_rmse"] = c.frame_rmse;
      cj["curves"] = nlohmann::ordered_json::array();
      for (const auto& coef : c.coefficients) cj["curves"].push_back(VectorToJson(coef));
      a.push_back(cj);
    }
    return a;
  };
  j["diphones"] = models(diphones);
  j["triphones"] = models(triphones);
  j["degree_selection"] = {{"degrees", selection.degrees},
                           {"lambdas", selection.lambdas},
                           {"cost", selection.cost},
                           {"cv_error", selection.cv_error},
                           {"rule", selection.rule}};
  return j;
}

CoarticulationModel CoarticulationModel::Read(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

CoarticulationModel CoarticulationModel::FromJson(const nlohmann::json& j,
                                                  const std::string& source) {
  const std::filesystem::path path = source;
  return WithJsonErrors(path, [&] {
    JsonFields f(j, path.string());
    f.CheckVersion("facemo-coart-model", 2);  // 2: with the learned model (learn/coart_file.h)
    return WithContext(path.string(), [&] {
      CoarticulationModel m;
      for (const auto& l : f.Array("lip_markers")) m.lip_markers.push_back(l.get<std::string>());
      m.neutral_takes = static_cast<int>(f.Integer("neutral_takes", 0));
      m.frames = static_cast<int>(f.Integer("frames", 0));
      const Eigen::Index d = static_cast<Eigen::Index>(3 * m.lip_markers.size());
      m.pca = PcaFromJson(f.Object("pca").json(), path.string(), d);
      const Eigen::Index k = m.pca.components.cols();
      m.selection.chosen_degree = static_cast<int>(f.Integer("degree"));
      m.selection.chosen_lambda = f.Number("lambda");
      if (m.selection.chosen_degree < 0 || m.selection.chosen_degree > 20) {
        ThrowFieldError(path.string(), "degree", "0..20",
                        std::to_string(m.selection.chosen_degree));
      }
      const JsonFields blend = f.Object("blend");
      m.blend_lambda = blend.Number("lambda");
      m.blend_n = static_cast<int>(blend.Integer("n"));
      if (j.contains("min_instances")) {
        const JsonFields mi = f.Object("min_instances");
        m.min_instances_diphone = static_cast<int>(mi.Integer("diphone", 1));
        m.min_instances_triphone = static_cast<int>(mi.Integer("triphone", 1));
      }
      for (const auto& [phone, s] : f.Object("phone_samples").json().items()) {
        m.samples[phone] = {
            VectorFromJson(s.at("mean"), path.string(), "phone_samples." + phone, k),
            s.value("count", 0)};
      }
      auto models = [&](const char* name, size_t len, std::map<std::string, CurveModel>& out) {
        for (const auto& cj : f.Array(name)) {
          CurveModel c;
          c.phones = cj.at("phones").get<std::vector<std::string>>();
          if (c.phones.size() != len) {
            throw Error(std::string(name) + ": expected " + std::to_string(len) + " phones each");
          }
          c.instances = cj.value("instances", 0);
          c.points = cj.value("points", 0);
          c.weight_rmse = cj.value("weight_rmse", 0.0);
          c.frame_rmse = cj.value("frame_rmse", 0.0);
          const auto& curves = cj.at("curves");
          if (!curves.is_array() || curves.size() != len) {
            throw Error(std::string(name) + " " + Join(c.phones) + ": expected " +
                        std::to_string(len) + " curves");
          }
          for (const auto& cv : curves) {
            c.coefficients.push_back(VectorFromJson(cv, path.string(),
                                                    std::string(name) + " " + Join(c.phones),
                                                    m.selection.chosen_degree + 1));
          }
          out[Join(c.phones)] = std::move(c);
        }
      };
      models("diphones", 2, m.diphones);
      models("triphones", 3, m.triphones);
      return m;
    });
  });
}

}  // namespace facemo::learn
