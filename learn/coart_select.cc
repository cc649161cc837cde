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

CoartSelection SelectCoartModel(const std::vector<LipTake>& takes, const CoartOptions& options,
                                int min_diphone, int min_triphone) {
  CoartSelection r;
  std::vector<std::pair<std::vector<LipTake>, std::vector<LipTake>>> folds;
  if (takes.size() >= 2) {
    const size_t k = std::min<size_t>(5, takes.size());
    for (size_t fold = 0; fold < k; ++fold) {
      std::vector<LipTake> tr, te;
      for (size_t i = 0; i < takes.size(); ++i) (i % k == fold ? te : tr).push_back(takes[i]);
      folds.emplace_back(std::move(tr), std::move(te));
    }
    r.folds = std::to_string(k) + " folds by take over the " + std::to_string(takes.size()) +
              " train takes";
  } else if (!takes.empty()) {
    // One take: up to 5 contiguous stretches of its phones, each held out in turn and the rest
    // (the parts before and after it) learned.
    const auto& t = takes.front();
    const size_t k = std::min<size_t>(5, t.phones.size() / 2);
    if (k < 2) {
      r.folds = "none: the one train take has fewer than 4 phones";
      return r;
    }
    for (size_t fold = 0; fold < k; ++fold) {
      const double t0 = fold == 0 ? 0.0 : t.phones[fold * t.phones.size() / k].start_s;
      const double t1 = fold + 1 == k ? 1e9 : t.phones[(fold + 1) * t.phones.size() / k].start_s;
      std::vector<LipTake> tr;
      if (fold > 0) tr.push_back(Slice(t, 0, t0));
      if (fold + 1 < k) tr.push_back(Slice(t, t1, 1e9));
      folds.push_back({std::move(tr), {Slice(t, t0, t1)}});
    }
    r.folds = std::to_string(k) +
              " folds by time over the one train take (contiguous stretches of its phones, each "
              "held out in turn)";
  } else {
    r.folds = "none: no takes";
    return r;
  }
  // The shrinkage is tuned only where folds by take exist (5 or more train takes): the two halves
  // of one take share too few contexts to rank it (measured: they chose 4 on Haskins, where the
  // default is better on both held-out directions).
  std::vector<double> shrinkages = {r.trajectory.shrinkage};
  if (takes.size() >= 5)
    shrinkages.assign(std::begin(kTrajectoryShrinkages), std::end(kTrajectoryShrinkages));
  const std::vector<double> ridges(std::begin(kWindowRidges), std::end(kWindowRidges));
  auto trajectory_name = [](double s) { return "trajectory(shrinkage " + FormatFixed(s, 2) + ")"; };
  auto window_name = [](double ridge) { return "window(ridge " + FormatFixed(ridge, 0) + ")"; };
  // Candidate name -> its errors summed over the held-out takes.
  std::map<std::string, SpanError> sq;
  auto add = [&](const std::string& name, const LipTake& t, const Eigen::MatrixXd& y) {
    const SpanError e = SpanSquaredError(t, y);
    if (e.frames == 0 || !std::isfinite(e.position_sq) || !std::isfinite(e.velocity_sq)) return;
    SpanError& s = sq[name];
    s.position_sq += e.position_sq, s.frames += e.frames;
    s.velocity_sq += e.velocity_sq, s.velocity_pairs += e.velocity_pairs;
  };
  // Pass 1: deng2006, every shrinkage, every ridge; the models kept per fold for the passes after.
  std::vector<std::map<double, TrajectoryModel>> trajectories(folds.size());
  std::vector<std::map<double, WindowModel>> windows(folds.size());
  std::vector<KeyShapes> fold_keys(folds.size());
  for (size_t k = 0; k < folds.size(); ++k) {
    const auto& [tr, te] = folds[k];
    const KeyShapes& keys = fold_keys[k] = PhoneMiddleKeyShapes(tr);
    CoarticulationModel coart = LearnCoarticulation(tr, options);
    coart.min_instances_diphone = min_diphone;
    coart.min_instances_triphone = min_triphone;
    for (const auto& t : te)
      add("deng2006", t, SynthesizeOverKeyShapes(coart, t.phones, keys, FrameTimes(t)));
    for (double shrinkage : shrinkages) {
      TrajectoryOptions o = r.trajectory;
      o.shrinkage = shrinkage;
      const TrajectoryModel& m = trajectories[k][shrinkage] = LearnTrajectoryModel(tr, o);
      for (const auto& t : te)
        add(trajectory_name(shrinkage), t, SynthesizeContext(m, t.phones, keys, FrameTimes(t)));
    }
    for (auto& w : LearnWindowModels(tr, r.window, ridges)) {
      for (const auto& t : te)
        add(window_name(w.options.ridge), t, SynthesizeContext(w, t.phones, keys, FrameTimes(t)));
      windows[k][w.options.ridge] = std::move(w);
    }
  }
  auto score = [&](const std::string& name) {  // what chooses (above); 1e300 if never scored
    const auto it = sq.find(name);
    if (it == sq.end() || it->second.frames == 0) return 1e300;
    const SpanError& e = it->second;
    const double v = e.velocity_pairs > 0 ? e.velocity_sq / e.velocity_pairs : 0.0;
    return std::sqrt(e.position_sq / e.frames +
                     kSelectionVelocityWeightS * kSelectionVelocityWeightS * v);
  };
  double best_trajectory = 1e300, best_window = 1e300;
  for (double s : shrinkages)
    if (score(trajectory_name(s)) < best_trajectory)
      best_trajectory = score(trajectory_name(s)), r.trajectory.shrinkage = s;
  for (double ridge : ridges)
    if (score(window_name(ridge)) < best_window)
      best_window = score(window_name(ridge)), r.window.ridge = ridge;
  // Pass 2: the best shrinkage with minimum-generation-error targets.
  const std::string mge_name = "trajectory(shrinkage " + FormatFixed(r.trajectory.shrinkage, 2) +
                               ", mge " + FormatFixed(kTrajectoryMgeRidge, 1) + ")";
  std::vector<TrajectoryModel> mge(folds.size());
  {
    TrajectoryOptions o = r.trajectory;
    o.mge_ridge = kTrajectoryMgeRidge;
    for (size_t k = 0; k < folds.size(); ++k) {
      mge[k] = LearnTrajectoryModel(folds[k].first, o);
      for (const auto& t : folds[k].second)
        add(mge_name, t, SynthesizeContext(mge[k], t.phones, fold_keys[k], FrameTimes(t)));
    }
    if (score(mge_name) < best_trajectory) best_trajectory = score(mge_name), r.trajectory = o;
  }
  // Pass 3: the fusion of the best two, over the same folds and models.
  auto fusion_name = [](double k) { return "fusion(kappa " + FormatFixed(k, 2) + ")"; };
  for (size_t k = 0; k < folds.size(); ++k) {
    const auto& [tr, te] = folds[k];
    const TrajectoryModel& tm =
        r.trajectory.mge_ridge > 0 ? mge[k] : trajectories[k].at(r.trajectory.shrinkage);
    const WindowModel& wm = windows[k].at(r.window.ridge);
    for (double kappa : kFusionKappas) {
      const FusionModel m = FuseModels(tr, tm, wm, kappa);
      for (const auto& t : te)
        add(fusion_name(kappa), t, SynthesizeContext(m, t.phones, fold_keys[k], FrameTimes(t)));
    }
  }
  double best_fusion = 1e300;
  for (double kappa : kFusionKappas)
    if (score(fusion_name(kappa)) < best_fusion)
      best_fusion = score(fusion_name(kappa)), r.fusion_kappa = kappa;
  for (const auto& [name, e] : sq) {
    CandidateScore& c = r.cv[name];
    c.rmse_mm = std::sqrt(e.position_sq / e.frames);
    c.velocity_rmse_mm_s = e.velocity_pairs > 0 ? std::sqrt(e.velocity_sq / e.velocity_pairs) : 0;
    c.score_mm = score(name);
  }
  double best = score("deng2006");
  if (best_trajectory < best) r.kind = CoartKind::kTrajectory, best = best_trajectory;
  if (best_window < best) r.kind = CoartKind::kWindow, best = best_window;
  if (best_fusion < best) r.kind = CoartKind::kFusion, best = best_fusion;
  return r;
}

}  // namespace facemo::learn
