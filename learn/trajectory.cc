#include "learn/trajectory.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/phonesets.h"
#include "core/visemes.h"
#include "learn/model_json.h"
#include "learn/pentadiagonal.h"

namespace facemo::learn {
namespace {

constexpr const char* kAll = "*";

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The viseme class of a phone (lower case), or the phone itself when the table has none.
std::string ClassKey(const std::string& phone) {
  static const VisemeTable table = DefaultVisemeTable();
  const std::string c = table.ClassOf(phone);
  return Lower(c.empty() ? phone : c);
}

// The context keys of phone `i` of `phones`, finest first, ending with kAll.
std::vector<std::string> ContextKeys(const std::vector<std::string>& phones, size_t i) {
  const std::string& c = phones[i];
  const std::string l = i > 0 ? phones[i - 1] : "sil";
  const std::string r = i + 1 < phones.size() ? phones[i + 1] : "sil";
  return {l + "-" + c + "+" + r, ClassKey(l) + "-" + c + "+" + ClassKey(r), c, "=" + ClassKey(c),
          kAll};
}

// Static, first and second derivative (per second) of the frames at f; false unless f-1, f and
// f+1 are all valid.
bool Features(const Eigen::MatrixXd& z, const std::vector<bool>& valid, Eigen::Index f, double rate,
              Eigen::VectorXd* o) {
  if (f < 1 || f + 1 >= z.cols()) return false;
  const auto u = static_cast<size_t>(f);
  if (!valid[u - 1] || !valid[u] || !valid[u + 1]) return false;
  const Eigen::Index d = z.rows();
  o->resize(3 * d);
  o->segment(0, d) = z.col(f);
  o->segment(d, d) = (z.col(f + 1) - z.col(f - 1)) * (rate / 2);
  o->segment(2 * d, d) = (z.col(f + 1) - 2 * z.col(f) + z.col(f - 1)) * (rate * rate);
  return true;
}

// The state (0..states-1) of time t within a phone [start, end).
int StateOf(double t, double start, double end, int states) {
  if (!(end > start)) return 0;
  const int s = static_cast<int>(std::floor((t - start) / (end - start) * states));
  return std::clamp(s, 0, states - 1);
}

// Index of the phone whose span holds t (the first or last phone outside them all).
size_t PhoneAt(const std::vector<TimedLabel>& phones, double t) {
  auto it = std::upper_bound(phones.begin(), phones.end(), t,
                             [](double v, const TimedLabel& p) { return v < p.end_s; });
  if (it == phones.end()) return phones.size() - 1;
  return static_cast<size_t>(it - phones.begin());
}

// A frame's Gaussian: mean and variance of [static; first; second derivative], PCA coordinates.
using Gaussian = std::pair<Eigen::VectorXd, Eigen::VectorXd>;

// The generation's normal equations (W^T P W) c = W^T P mu of coordinate j over frames with
// Gaussians g, time step h: the bands of W^T P W and the right-hand side. W's rows are the
// identity, the central difference (c_{t+1} - c_{t-1}) / 2h and (c_{t+1} - 2 c_t + c_{t-1}) / h^2.
void GenerationSystem(const std::vector<const Gaussian*>& g, Eigen::Index j, Eigen::Index d,
                      double h, Eigen::VectorXd* a0, Eigen::VectorXd* a1, Eigen::VectorXd* a2,
                      Eigen::VectorXd* b) {
  const auto n = static_cast<Eigen::Index>(g.size());
  a0->setZero(n), a1->setZero(n), a2->setZero(n), b->setZero(n);
  const double w1[3] = {-1 / (2 * h), 0, 1 / (2 * h)};
  const double w2[3] = {1 / (h * h), -2 / (h * h), 1 / (h * h)};
  // One derivative row with coefficients w over the frames f-1, f, f+1: w w^T into the bands.
  auto add_row = [&](Eigen::Index f, const double w[3], double mean_r, double precision) {
    for (int u = 0; u < 3; ++u) {
      (*b)(f - 1 + u) += precision * w[u] * mean_r;
      (*a0)(f - 1 + u) += precision * w[u] * w[u];
    }
    (*a1)(f) += precision * w[1] * w[0], (*a1)(f + 1) += precision * w[2] * w[1];  // (i, i-1)
    (*a2)(f + 1) += precision * w[2] * w[0];                                       // (i, i-2)
  };
  for (Eigen::Index f = 0; f < n; ++f) {
    const auto& [mu, var] = *g[static_cast<size_t>(f)];
    (*a0)(f) += 1 / var(j);
    (*b)(f) += mu(j) / var(j);
    if (f == 0 || f + 1 == n) continue;
    add_row(f, w1, mu(d + j), 1 / var(d + j));
    add_row(f, w2, mu(2 * d + j), 1 / var(2 * d + j));
  }
}

// The Gaussian of every frame at `times` for `phones`, one per phone and state (kept in `cache`);
// with `which`, each frame's (phone, state).
std::vector<const Gaussian*> FrameGaussians(const TrajectoryModel& m,
                                            const std::vector<TimedLabel>& phones,
                                            const std::vector<double>& times,
                                            std::map<std::pair<size_t, int>, Gaussian>* cache,
                                            std::vector<std::pair<size_t, int>>* which) {
  std::vector<std::string> labels;
  for (const auto& p : phones) labels.push_back(TrajectoryPhone(p.label));
  std::vector<const Gaussian*> g(times.size());
  if (which) which->resize(times.size());
  for (size_t f = 0; f < times.size(); ++f) {
    const double t = times[f];
    const size_t i = PhoneAt(phones, t);
    const int s = StateOf(std::clamp(t, phones[i].start_s, phones[i].end_s), phones[i].start_s,
                          phones[i].end_s, m.options.states);
    auto [it, fresh] = cache->try_emplace({i, s});
    if (fresh) m.StateGaussian(labels, i, s, &it->second.first, &it->second.second);
    g[f] = &it->second;
    if (which) (*which)[f] = {i, s};
  }
  return g;
}

// Minimum generation error training (Wu and Wang, ICASSP 2006), for the static means only: per
// phone and state a correction of the static mean (PCA coordinates) such that the trajectories
// generated for the training takes' own phones and times come closest to their recordings, with
// ridge `options.mge_ridge`. The generated trajectory is linear in the static means, c = c0 +
// K^-1 P0 S delta (K the generation matrix, P0 the static precisions, S which frame is which
// phone and state), so the corrections are one ridge regression per coordinate. Maximum
// likelihood takes the frames' mean for a target; the smoothing of generation then undershoots it
// wherever phones are short, and the corrected targets lie beyond what fast speech reached.
void FitStaticCorrections(const std::vector<LipTake>& takes, TrajectoryModel* m) {
  const Eigen::Index d = m->dimensions;
  const int states = m->options.states;
  std::map<std::string, int> label_index;
  for (const auto& t : takes)
    for (const auto& p : t.phones)
      label_index.try_emplace(TrajectoryPhone(p.label), static_cast<int>(label_index.size()));
  const Eigen::Index params = static_cast<Eigen::Index>(label_index.size()) * states;
  if (params == 0) return;
  std::vector<Eigen::MatrixXd> normal(static_cast<size_t>(d),
                                      Eigen::MatrixXd::Zero(params, params));
  std::vector<Eigen::VectorXd> rhs(static_cast<size_t>(d), Eigen::VectorXd::Zero(params));
  for (const auto& t : takes) {
    if (t.phones.empty() || t.frames.cols() < 3) continue;
    const std::vector<double> times = FrameTimes(t);
    const auto n = static_cast<Eigen::Index>(times.size());
    std::map<std::pair<size_t, int>, Gaussian> cache;
    std::vector<std::pair<size_t, int>> which;
    const auto g = FrameGaussians(*m, t.phones, times, &cache, &which);
    // Each frame's parameter, and the parameters this take uses (its columns).
    std::vector<Eigen::Index> param(static_cast<size_t>(n));
    std::map<Eigen::Index, Eigen::Index> column;
    for (Eigen::Index f = 0; f < n; ++f) {
      const auto [i, s] = which[static_cast<size_t>(f)];
      param[static_cast<size_t>(f)] =
          label_index.at(TrajectoryPhone(t.phones[i].label)) * states + s;
      column.try_emplace(param[static_cast<size_t>(f)], static_cast<Eigen::Index>(column.size()));
    }
    std::vector<Eigen::Index> valid;
    for (Eigen::Index f = 0; f < n; ++f)
      if (t.valid[static_cast<size_t>(f)]) valid.push_back(f);
    if (valid.empty()) continue;
    const Eigen::MatrixXd z = m->basis.transpose() * (t.frames.colwise() - m->mean);
    const double h = 1 / t.rate_hz;
    Eigen::VectorXd a0, a1, a2, b, base, e, col;
    Pentadiagonal ldl;
    const auto cols = static_cast<Eigen::Index>(column.size());
    Eigen::MatrixXd gv(static_cast<Eigen::Index>(valid.size()), cols);
    Eigen::VectorXd residual(static_cast<Eigen::Index>(valid.size()));
    for (Eigen::Index j = 0; j < d; ++j) {
      GenerationSystem(g, j, d, h, &a0, &a1, &a2, &b);
      if (!ldl.Factor(a0, a1, a2)) continue;
      ldl.Solve(b, &base);
      for (const auto& [p, c] : column) {
        e.setZero(n);
        for (Eigen::Index f = 0; f < n; ++f)
          if (param[static_cast<size_t>(f)] == p) e(f) = 1 / g[static_cast<size_t>(f)]->second(j);
        ldl.Solve(e, &col);
        for (size_t v = 0; v < valid.size(); ++v)
          gv(static_cast<Eigen::Index>(v), c) = col(valid[v]);
      }
      for (size_t v = 0; v < valid.size(); ++v)
        residual(static_cast<Eigen::Index>(v)) = z(j, valid[v]) - base(valid[v]);
      Eigen::MatrixXd gtg = Eigen::MatrixXd::Zero(cols, cols);
      gtg.selfadjointView<Eigen::Lower>().rankUpdate(gv.transpose());
      gtg = gtg.selfadjointView<Eigen::Lower>();
      const Eigen::VectorXd gtr = gv.transpose() * residual;
      for (const auto& [p, c] : column) {
        rhs[static_cast<size_t>(j)](p) += gtr(c);
        for (const auto& [q, k] : column) normal[static_cast<size_t>(j)](p, q) += gtg(c, k);
      }
    }
  }
  for (const auto& [label, index] : label_index)
    m->static_correction[label].assign(static_cast<size_t>(states), Eigen::VectorXd::Zero(d));
  for (Eigen::Index j = 0; j < d; ++j) {
    Eigen::MatrixXd a = normal[static_cast<size_t>(j)];
    a.diagonal().array() += m->options.mge_ridge;
    const Eigen::VectorXd delta = a.ldlt().solve(rhs[static_cast<size_t>(j)]);
    for (const auto& [label, index] : label_index)
      for (int s = 0; s < states; ++s)
        m->static_correction[label][static_cast<size_t>(s)](j) = delta(index * states + s);
  }
}

}  // namespace

std::string TrajectoryPhone(const std::string& label) {
  return ToArpabet(PhoneSet::kArpabet, label).value_or(label);
}

void TrajectoryOptions::Check() const {
  if (states < 1 || states > 10)
    ThrowFieldError("trajectory options", "states", "1..10", std::to_string(states));
  if (!(shrinkage >= 0 && shrinkage <= 1e6))
    ThrowFieldError("trajectory options", "shrinkage", "0..1e6 pseudo-instances",
                    std::to_string(shrinkage));
  if (!(variance_floor > 0 && variance_floor <= 1))
    ThrowFieldError("trajectory options", "variance_floor", "in (0, 1]",
                    std::to_string(variance_floor));
  if (!(mge_ridge >= 0 && mge_ridge <= 1e12))
    ThrowFieldError("trajectory options", "mge_ridge", "0 (off) .. 1e12",
                    std::to_string(mge_ridge));
}

TrajectoryModel LearnTrajectoryModel(const std::vector<LipTake>& takes,
                                     const TrajectoryOptions& options) {
  options.Check();
  if (takes.empty()) throw Error("trajectory model: no takes to learn from");
  TrajectoryModel m;
  m.options = options;
  m.dimensions = static_cast<int>(takes.front().frames.rows());
  const Eigen::Index d = m.dimensions;
  // 1. The decorrelating basis: a full-rank PCA of every valid training frame.
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(d);
  Eigen::MatrixXd outer = Eigen::MatrixXd::Zero(d, d);
  double count = 0;
  for (const auto& t : takes) {
    if (t.frames.rows() != d)
      throw Error("trajectory model: take " + t.name + " has " + std::to_string(t.frames.rows()) +
                  " coordinates, the first take " + std::to_string(d));
    for (Eigen::Index f = 0; f < t.frames.cols(); ++f) {
      if (!t.valid[static_cast<size_t>(f)]) continue;
      sum += t.frames.col(f);
      outer += t.frames.col(f) * t.frames.col(f).transpose();
      ++count;
    }
  }
  if (count < 3) throw Error("trajectory model: fewer than 3 valid frames to learn from");
  m.mean = sum / count;
  const Eigen::MatrixXd cov = outer / count - m.mean * m.mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  m.basis = eig.eigenvectors().rowwise().reverse();  // largest variance first
  m.frames = static_cast<int>(count);
  m.takes = static_cast<int>(takes.size());

  // 2. Per phone instance and state: the mean feature vector and its mean square, added with
  // weight 1 to every context level it belongs to.
  const int states = options.states;
  for (const auto& t : takes) {
    if (t.phones.empty()) continue;
    const Eigen::MatrixXd z = m.basis.transpose() * (t.frames.colwise() - m.mean);
    std::vector<std::string> phones;
    for (const auto& p : t.phones) phones.push_back(TrajectoryPhone(p.label));
    for (size_t i = 0; i < phones.size(); ++i) {
      const auto& p = t.phones[i];
      std::vector<Eigen::VectorXd> s1(static_cast<size_t>(states), Eigen::VectorXd::Zero(3 * d));
      std::vector<Eigen::VectorXd> s2 = s1;
      std::vector<int> n(static_cast<size_t>(states), 0);
      const auto f0 = static_cast<Eigen::Index>(std::ceil(p.start_s * t.rate_hz));
      const auto f1 = static_cast<Eigen::Index>(std::ceil(p.end_s * t.rate_hz));
      Eigen::VectorXd o;
      for (Eigen::Index f = std::max<Eigen::Index>(f0, 0); f < f1 && f < t.frames.cols(); ++f) {
        if (!Features(z, t.valid, f, t.rate_hz, &o)) continue;
        const auto s = static_cast<size_t>(StateOf(f / t.rate_hz, p.start_s, p.end_s, states));
        s1[s] += o;
        s2[s] += o.cwiseAbs2();
        ++n[s];
      }
      for (const auto& key : ContextKeys(phones, i)) {
        auto& entry = m.contexts[key];
        if (entry.empty()) {
          entry.assign(static_cast<size_t>(states),
                       {0, Eigen::VectorXd::Zero(3 * d), Eigen::VectorXd::Zero(3 * d)});
        }
        for (size_t s = 0; s < static_cast<size_t>(states); ++s) {
          if (n[s] == 0) continue;
          entry[s].n += 1;
          entry[s].sum += s1[s] / n[s];
          entry[s].sum_sq += s2[s] / n[s];
        }
      }
    }
  }
  if (!m.contexts.count(kAll) || m.contexts[kAll][0].n == 0)
    throw Error("trajectory model: no phone of the takes has three valid frames in a row");
  // 3. The static targets by minimum generation error.
  if (options.mge_ridge > 0) FitStaticCorrections(takes, &m);
  return m;
}

void TrajectoryModel::StateGaussian(const std::vector<std::string>& phones, size_t index, int s,
                                    Eigen::VectorXd* mean_out,
                                    Eigen::VectorXd* variance_out) const {
  const auto keys = ContextKeys(phones, index);
  const auto st = static_cast<size_t>(s);
  // From the coarsest level to the finest, each shrunk towards the one before.
  const auto& everything = contexts.at(kAll);
  const StateStatistics& all = everything[st];
  Eigen::VectorXd mu = all.sum / std::max(all.n, 1e-12);
  Eigen::VectorXd m2 = all.sum_sq / std::max(all.n, 1e-12);
  // The floor: a share of each feature's variance over every phone and state (a state's own
  // variance can vanish, e.g. the derivative where every phone holds still).
  double n_all = 0;
  Eigen::VectorXd s1 = Eigen::VectorXd::Zero(mu.size()), s2 = s1;
  for (const auto& e : everything) n_all += e.n, s1 += e.sum, s2 += e.sum_sq;
  const Eigen::VectorXd pooled_mean = s1 / std::max(n_all, 1e-12);
  const Eigen::VectorXd floor =
      ((s2 / std::max(n_all, 1e-12) - pooled_mean.cwiseAbs2()).cwiseMax(0.0) *
       options.variance_floor)
          .cwiseMax(1e-9);
  const double tau = options.shrinkage;
  for (auto it = keys.rbegin() + 1; it != keys.rend(); ++it) {
    const auto c = contexts.find(*it);
    if (c == contexts.end() || c->second[st].n == 0) continue;
    const StateStatistics& k = c->second[st];
    const Eigen::VectorXd mu_k = (k.sum + tau * mu) / (k.n + tau);
    m2 = (k.sum_sq + tau * m2) / (k.n + tau);
    mu = mu_k;
  }
  *variance_out = (m2 - mu.cwiseAbs2()).cwiseMax(floor);
  if (const auto c = static_correction.find(phones[index]); c != static_correction.end())
    mu.head(dimensions) += c->second[st];
  *mean_out = mu;
}

Eigen::MatrixXd TrajectoryModel::Synthesize(const std::vector<TimedLabel>& phones,
                                            const std::vector<double>& times) const {
  return Synthesize(phones, times, nullptr, nullptr);
}

Eigen::MatrixXd TrajectoryModel::Synthesize(const std::vector<TimedLabel>& phones,
                                            const std::vector<double>& times,
                                            const Eigen::MatrixXd* prior,
                                            const Eigen::VectorXd* prior_variance,
                                            const std::vector<ContactPin>* pins) const {
  const Eigen::Index d = dimensions, n = static_cast<Eigen::Index>(times.size());
  Eigen::MatrixXd out(d, n);
  if (n == 0) return out;
  if (phones.empty()) {
    out.colwise() = mean;
    return out;
  }
  std::map<std::pair<size_t, int>, Gaussian> cache;
  const auto g = FrameGaussians(*this, phones, times, &cache, nullptr);
  // The time step of the output (uniform frames are what the derivative statistics assume).
  const double h = n > 1 ? (times.back() - times.front()) / static_cast<double>(n - 1) : 1.0;
  Eigen::MatrixXd z(d, n);
  Eigen::MatrixXd zp;  // the prior in PCA coordinates
  if (prior != nullptr) {
    if (prior_variance == nullptr || prior->rows() != d || prior->cols() != n ||
        prior_variance->size() != d)
      throw Error("trajectory model: a prior of " + std::to_string(prior->rows()) + " x " +
                  std::to_string(prior->cols()) + " for " + std::to_string(d) + " x " +
                  std::to_string(n) + " frames");
    zp = basis.transpose() * (prior->colwise() - mean);
  }
  std::vector<ContactPin> used;
  if (pins)
    for (const auto& p : *pins)
      if (p.frame >= 0 && p.frame < n && p.functionals.cols() == d) used.push_back(p);
  Eigen::VectorXd a0, a1, a2, b, x;
  Pentadiagonal ldl;
  // Coordinate j's system, with the prior and (when `held` has them) the pinned frames held at
  // their targets in PCA coordinates.
  const Eigen::MatrixXd* held = nullptr;
  auto solve = [&](Eigen::Index j) {
    GenerationSystem(g, j, d, h, &a0, &a1, &a2, &b);
    if (prior != nullptr) {
      const double pp = 1 / (*prior_variance)(j);
      for (Eigen::Index f = 0; f < n; ++f)
        if (std::isfinite(zp(j, f))) a0(f) += pp, b(f) += pp * zp(j, f);
    }
    if (held)
      for (size_t r = 0; r < used.size(); ++r) {
        const Eigen::Index f = used[r].frame;
        const double big = 1e8 * a0(f);
        a0(f) += big, b(f) += big * (*held)(j, static_cast<Eigen::Index>(r));
      }
    if (!ldl.Factor(a0, a1, a2))
      throw Error("trajectory model: the generation system is not positive definite");
    ldl.Solve(b, &x);
    z.row(j) = x.transpose();
  };
  Eigen::MatrixXd variance(d, static_cast<Eigen::Index>(used.size()));  // posterior, at the pins
  for (Eigen::Index j = 0; j < d; ++j) {
    solve(j);
    if (used.empty()) continue;
    const Eigen::VectorXd inverse = ldl.InverseDiagonal();
    for (size_t r = 0; r < used.size(); ++r)
      variance(j, static_cast<Eigen::Index>(r)) = inverse(used[r].frame);
  }
  if (!used.empty()) {
    // Each pinned frame moved by Sigma V' (V Sigma V')^-1 (target - A x), V = A basis.
    Eigen::MatrixXd targets(d, static_cast<Eigen::Index>(used.size()));
    for (size_t r = 0; r < used.size(); ++r) {
      const auto k = static_cast<Eigen::Index>(r);
      const ContactPin& p = used[r];
      const Eigen::MatrixXd v = p.functionals * basis;
      const Eigen::VectorXd residual = p.target - p.functionals * (basis * z.col(p.frame) + mean);
      const Eigen::MatrixXd sv = variance.col(k).asDiagonal() * v.transpose();
      targets.col(k) = z.col(p.frame) + sv * (v * sv).ldlt().solve(residual);
    }
    held = &targets;
    for (Eigen::Index j = 0; j < d; ++j) solve(j);
  }
  out = (basis * z).colwise() + mean;
  return out;
}

nlohmann::json TrajectoryModel::ToJson() const {
  nlohmann::json ctx = nlohmann::json::object();
  for (const auto& [key, sts] : contexts) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : sts)
      a.push_back({{"n", s.n}, {"sum", VectorToJson(s.sum)}, {"sum_sq", VectorToJson(s.sum_sq)}});
    ctx[key] = a;
  }
  nlohmann::json corrections = nlohmann::json::object();
  for (const auto& [label, per_state] : static_correction) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& c : per_state) a.push_back(nlohmann::json(VectorToJson(c)));
    corrections[label] = a;
  }
  nlohmann::json basis_j = nlohmann::json::array();
  for (Eigen::Index c = 0; c < basis.cols(); ++c)
    basis_j.push_back(nlohmann::json(VectorToJson(basis.col(c))));
  return {{"states", options.states},
          {"shrinkage", options.shrinkage},
          {"variance_floor", options.variance_floor},
          {"mge_ridge", options.mge_ridge},
          {"static_correction", corrections},
          {"dimensions", dimensions},
          {"mean_mm", VectorToJson(mean)},
          {"basis", basis_j},
          {"takes", takes},
          {"frames", frames},
          {"contexts", ctx}};
}

TrajectoryModel TrajectoryModel::FromJson(const nlohmann::json& j, const std::string& source) {
  return WithJsonErrors(source, [&] {
    const JsonFields f(j, source);
    TrajectoryModel m;
    m.options.states = static_cast<int>(f.Integer("states"));
    m.options.shrinkage = f.Number("shrinkage");
    m.options.variance_floor = f.Number("variance_floor");
    m.options.mge_ridge = f.Number("mge_ridge", 0.0);  // files before it: off
    WithContext(source, [&] { m.options.Check(); });
    m.dimensions = static_cast<int>(f.Integer("dimensions"));
    if (m.dimensions < 1 || m.dimensions > 3000)
      ThrowFieldError(source, "dimensions", "1..3000", std::to_string(m.dimensions));
    const Eigen::Index d = m.dimensions;
    m.mean = VectorFromJson(f.Array("mean_mm"), source, "mean_mm", d);
    const auto& b = f.Array("basis");
    if (static_cast<Eigen::Index>(b.size()) != d)
      ThrowFieldError(source, "basis", std::to_string(d) + " columns", std::to_string(b.size()));
    m.basis.resize(d, d);
    for (Eigen::Index c = 0; c < d; ++c)
      m.basis.col(c) = VectorFromJson(b[static_cast<size_t>(c)], source, "basis", d);
    m.takes = static_cast<int>(f.Integer("takes", 0));
    m.frames = static_cast<int>(f.Integer("frames", 0));
    const JsonFields ctx = f.Object("contexts");
    for (const auto& [key, a] : ctx.json().items()) {
      if (!a.is_array() || static_cast<int>(a.size()) != m.options.states)
        ThrowFieldError(source, "contexts." + key, std::to_string(m.options.states) + " states",
                        a.dump().substr(0, 40));
      auto& entry = m.contexts[key];
      for (const auto& s : a) {
        const JsonFields sf(s, source, "contexts." + key + ".");
        StateStatistics st;
        st.n = sf.Number("n");
        if (!(st.n >= 0)) ThrowFieldError(source, sf.FieldName("n"), ">= 0", s.at("n").dump());
        st.sum = VectorFromJson(sf.Array("sum"), source, sf.FieldName("sum"), 3 * d);
        st.sum_sq = VectorFromJson(sf.Array("sum_sq"), source, sf.FieldName("sum_sq"), 3 * d);
        entry.push_back(std::move(st));
      }
    }
    if (!m.contexts.count(kAll) || m.contexts.at(kAll)[0].n <= 0)
      ThrowFieldError(source, "contexts.*", "the statistics of every phone", "none");
    if (f.Has("static_correction")) {
      for (const auto& [label, a] : f.Object("static_correction").json().items()) {
        const std::string field = "static_correction." + label;
        if (!a.is_array() || static_cast<int>(a.size()) != m.options.states)
          ThrowFieldError(source, field, std::to_string(m.options.states) + " states",
                          a.dump().substr(0, 40));
        auto& entry = m.static_correction[label];
        for (const auto& c : a) entry.push_back(VectorFromJson(c, source, field, d));
      }
    }
    return m;
  });
}

}  // namespace facemo::learn
