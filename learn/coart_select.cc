#include "learn/coart_select.h"

#include <algorithm>
#include <cmath>

#include "core/numbers.h"

namespace facemo::learn {
const char* CoartKindName(CoartKind kind) {
  switch (kind) {
    case CoartKind::kDeng2006:
      return "deng2006";
    case CoartKind::kTrajectory:
      return "trajectory";
    case CoartKind::kWindow:
      return "window";
    case CoartKind::kFusion:
      return "fusion";
  }
  return "?";
}

std::optional<CoartKind> CoartKindFromName(const std::string& name) {
  for (CoartKind k :
       {CoartKind::kDeng2006, CoartKind::kTrajectory, CoartKind::kWindow, CoartKind::kFusion})
    if (name == CoartKindName(k)) return k;
  return std::nullopt;
}

Eigen::MatrixXd SynthesizeOverKeyShapes(const CoarticulationModel& model,
                                        const std::vector<TimedLabel>& phones,
                                        const KeyShapes& keys, const std::vector<double>& times,
                                        SynthesisStats* stats) {
  std::vector<TimedLabel> known;
  std::vector<Eigen::VectorXd> offsets;
  for (const auto& p : phones) {
    const auto it = keys.find(p.label);
    if (it == keys.end()) continue;
    known.push_back(p);
    offsets.push_back(it->second - model.pca.mean);
  }
  if (known.empty())
    return Eigen::MatrixXd::Constant(model.pca.mean.size(), static_cast<Eigen::Index>(times.size()),
                                     std::nan(""));
  Eigen::MatrixXd out = model.Synthesize(known, offsets, times, stats);
  out.colwise() += model.pca.mean;
  return out;
}

SpanError SpanSquaredError(const LipTake& truth, const Eigen::MatrixXd& y) {
  SpanError e;
  if (truth.phones.empty()) return e;
  const double t0 = PhoneMiddle(truth.phones.front()), t1 = PhoneMiddle(truth.phones.back());
  const double sensors = static_cast<double>(truth.frames.rows() / 3);
  const Eigen::Index n = std::min(truth.frames.cols(), y.cols());
  std::vector<bool> scored(static_cast<size_t>(n), false);
  for (Eigen::Index f = 0; f < n; ++f) {
    const double t = f / truth.rate_hz;
    if (t < t0 - 1e-9 || t > t1 + 1e-9 || !truth.valid[static_cast<size_t>(f)] ||
        !y.col(f).allFinite())
      continue;
    scored[static_cast<size_t>(f)] = true;
    e.position_sq += (y.col(f) - truth.frames.col(f)).squaredNorm() / sensors;
    ++e.frames;
  }
  // Velocities over kSelectionVelocityStepS (whole frames, at least one).
  const Eigen::Index h = std::max<Eigen::Index>(
      1, static_cast<Eigen::Index>(std::lround(kSelectionVelocityStepS * truth.rate_hz)));
  const double per_s = truth.rate_hz / static_cast<double>(h);
  for (Eigen::Index f = h; f < n; ++f) {
    if (!scored[static_cast<size_t>(f)] || !scored[static_cast<size_t>(f - h)]) continue;
    const Eigen::VectorXd d =
        (y.col(f) - y.col(f - h)) - (truth.frames.col(f) - truth.frames.col(f - h));
    e.velocity_sq += d.squaredNorm() * per_s * per_s / sensors;
    ++e.velocity_pairs;
  }
  return e;
}

namespace {

using Fold = std::pair<std::vector<LipTake>, std::vector<LipTake>>;  // train, held out

// Folds by take (up to 5); one take: up to 5 contiguous stretches of its phones, each held out in
// turn and the rest (the parts before and after it) learned. `how` says which; no folds when
// there are too few phones or takes.
std::vector<Fold> SelectionFolds(const std::vector<LipTake>& takes, std::string& how) {
  std::vector<Fold> folds;
  if (takes.size() >= 2) {
    const size_t k = std::min<size_t>(5, takes.size());
    for (size_t fold = 0; fold < k; ++fold) {
      std::vector<LipTake> tr, te;
      for (size_t i = 0; i < takes.size(); ++i) (i % k == fold ? te : tr).push_back(takes[i]);
      folds.emplace_back(std::move(tr), std::move(te));
    }
    how = std::to_string(k) + " folds by take over the " + std::to_string(takes.size()) +
          " train takes";
    return folds;
  }
  if (takes.empty()) {
    how = "none: no takes";
    return folds;
  }
  const auto& t = takes.front();
  const size_t k = std::min<size_t>(5, t.phones.size() / 2);
  if (k < 2) {
    how = "none: the one train take has fewer than 4 phones";
    return folds;
  }
  for (size_t fold = 0; fold < k; ++fold) {
    const double t0 = fold == 0 ? 0.0 : t.phones[fold * t.phones.size() / k].start_s;
    const double t1 = fold + 1 == k ? 1e9 : t.phones[(fold + 1) * t.phones.size() / k].start_s;
    std::vector<LipTake> tr;
    if (fold > 0) tr.push_back(Slice(t, 0, t0));
    if (fold + 1 < k) tr.push_back(Slice(t, t1, 1e9));
    folds.push_back({std::move(tr), {Slice(t, t0, t1)}});
  }
  how = std::to_string(k) +
        " folds by time over the one train take (contiguous stretches of its phones, each "
        "held out in turn)";
  return folds;
}

// Each candidate's errors summed over the held-out takes, by name.
class HeldOutErrors {
 public:
  void Add(const std::string& name, const LipTake& t, const Eigen::MatrixXd& y) {
    const SpanError e = SpanSquaredError(t, y);
    if (e.frames == 0 || !std::isfinite(e.position_sq) || !std::isfinite(e.velocity_sq)) return;
    SpanError& s = sq_[name];
    s.position_sq += e.position_sq, s.frames += e.frames;
    s.velocity_sq += e.velocity_sq, s.velocity_pairs += e.velocity_pairs;
  }
  // What chooses (coart_select.h); 1e300 if never scored.
  double Score(const std::string& name) const {
    const auto it = sq_.find(name);
    if (it == sq_.end() || it->second.frames == 0) return 1e300;
    const SpanError& e = it->second;
    const double v = e.velocity_pairs > 0 ? e.velocity_sq / e.velocity_pairs : 0.0;
    return std::sqrt(e.position_sq / e.frames +
                     kSelectionVelocityWeightS * kSelectionVelocityWeightS * v);
  }
  void Report(std::map<std::string, CandidateScore>& cv) const {
    for (const auto& [name, e] : sq_) {
      CandidateScore& c = cv[name];
      c.rmse_mm = std::sqrt(e.position_sq / e.frames);
      c.velocity_rmse_mm_s = e.velocity_pairs > 0 ? std::sqrt(e.velocity_sq / e.velocity_pairs) : 0;
      c.score_mm = Score(name);
    }
  }

 private:
  std::map<std::string, SpanError> sq_;
};

std::string TrajectoryName(double s) { return "trajectory(shrinkage " + FormatFixed(s, 2) + ")"; }
std::string WindowName(double ridge) { return "window(ridge " + FormatFixed(ridge, 0) + ")"; }
std::string FusionName(double k) { return "fusion(kappa " + FormatFixed(k, 2) + ")"; }

// The models learned on one fold's train takes, kept for the passes after the first.
struct FoldModels {
  KeyShapes keys;
  std::map<double, TrajectoryModel> trajectories;  // by shrinkage
  std::map<double, WindowModel> windows;           // by ridge
  TrajectoryModel mge;
};

// Pass 1: deng2006, every shrinkage, every ridge.
std::vector<FoldModels> ScoreFirstPass(const std::vector<Fold>& folds, const CoartOptions& options,
                                       int min_diphone, int min_triphone,
                                       const std::vector<double>& shrinkages,
                                       const std::vector<double>& ridges, const CoartSelection& r,
                                       HeldOutErrors& errors) {
  std::vector<FoldModels> models(folds.size());
  for (size_t k = 0; k < folds.size(); ++k) {
    const auto& [tr, te] = folds[k];
    FoldModels& m = models[k];
    m.keys = PhoneMiddleKeyShapes(tr);
    CoarticulationModel coart = LearnCoarticulation(tr, options);
    coart.min_instances_diphone = min_diphone;
    coart.min_instances_triphone = min_triphone;
    for (const auto& t : te)
      errors.Add("deng2006", t, SynthesizeOverKeyShapes(coart, t.phones, m.keys, FrameTimes(t)));
    for (double shrinkage : shrinkages) {
      TrajectoryOptions o = r.trajectory;
      o.shrinkage = shrinkage;
      const TrajectoryModel& tm = m.trajectories[shrinkage] = LearnTrajectoryModel(tr, o);
      for (const auto& t : te)
        errors.Add(TrajectoryName(shrinkage), t,
                   SynthesizeContext(tm, t.phones, m.keys, FrameTimes(t)));
    }
    for (auto& w : LearnWindowModels(tr, r.window, ridges)) {
      for (const auto& t : te)
        errors.Add(WindowName(w.options.ridge), t,
                   SynthesizeContext(w, t.phones, m.keys, FrameTimes(t)));
      m.windows[w.options.ridge] = std::move(w);
    }
  }
  return models;
}

}  // namespace

CoartSelection SelectCoartModel(const std::vector<LipTake>& takes, const CoartOptions& options,
                                int min_diphone, int min_triphone) {
  CoartSelection r;
  const std::vector<Fold> folds = SelectionFolds(takes, r.folds);
  if (folds.empty()) return r;
  // The shrinkage is tuned only where folds by take exist (5 or more train takes): the two halves
  // of one take share too few contexts to rank it (measured: they chose 4 on Haskins, where the
  // default is better on both held-out directions).
  std::vector<double> shrinkages = {r.trajectory.shrinkage};
  if (takes.size() >= 5)
    shrinkages.assign(std::begin(kTrajectoryShrinkages), std::end(kTrajectoryShrinkages));
  const std::vector<double> ridges(std::begin(kWindowRidges), std::end(kWindowRidges));
  HeldOutErrors errors;
  std::vector<FoldModels> models =
      ScoreFirstPass(folds, options, min_diphone, min_triphone, shrinkages, ridges, r, errors);
  double best_trajectory = 1e300, best_window = 1e300;
  for (double s : shrinkages)
    if (errors.Score(TrajectoryName(s)) < best_trajectory)
      best_trajectory = errors.Score(TrajectoryName(s)), r.trajectory.shrinkage = s;
  for (double ridge : ridges)
    if (errors.Score(WindowName(ridge)) < best_window)
      best_window = errors.Score(WindowName(ridge)), r.window.ridge = ridge;

  // Pass 2: the best shrinkage with minimum-generation-error targets.
  const std::string mge_name = "trajectory(shrinkage " + FormatFixed(r.trajectory.shrinkage, 2) +
                               ", mge " + FormatFixed(kTrajectoryMgeRidge, 1) + ")";
  TrajectoryOptions mge_options = r.trajectory;
  mge_options.mge_ridge = kTrajectoryMgeRidge;
  for (size_t k = 0; k < folds.size(); ++k) {
    models[k].mge = LearnTrajectoryModel(folds[k].first, mge_options);
    for (const auto& t : folds[k].second)
      errors.Add(mge_name, t,
                 SynthesizeContext(models[k].mge, t.phones, models[k].keys, FrameTimes(t)));
  }
  if (errors.Score(mge_name) < best_trajectory)
    best_trajectory = errors.Score(mge_name), r.trajectory = mge_options;

  // Pass 3: the fusion of the best two, over the same folds and models.
  for (size_t k = 0; k < folds.size(); ++k) {
    const auto& [tr, te] = folds[k];
    const FoldModels& m = models[k];
    const TrajectoryModel& tm =
        r.trajectory.mge_ridge > 0 ? m.mge : m.trajectories.at(r.trajectory.shrinkage);
    const WindowModel& wm = m.windows.at(r.window.ridge);
    for (double kappa : kFusionKappas) {
      const FusionModel fm = FuseModels(tr, tm, wm, kappa);
      for (const auto& t : te)
        errors.Add(FusionName(kappa), t, SynthesizeContext(fm, t.phones, m.keys, FrameTimes(t)));
    }
  }
  double best_fusion = 1e300;
  for (double kappa : kFusionKappas)
    if (errors.Score(FusionName(kappa)) < best_fusion)
      best_fusion = errors.Score(FusionName(kappa)), r.fusion_kappa = kappa;

  errors.Report(r.cv);
  double best = errors.Score("deng2006");
  if (best_trajectory < best) r.kind = CoartKind::kTrajectory, best = best_trajectory;
  if (best_window < best) r.kind = CoartKind::kWindow, best = best_window;
  if (best_fusion < best) r.kind = CoartKind::kFusion, best = best_fusion;
  return r;
}

}  // namespace facemo::learn
