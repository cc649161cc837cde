#include "learn/stages.h"

#include <algorithm>
#include <cmath>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/options.h"
#include "core/output_folder.h"
#include "core/take.h"
#include "learn/cards.h"
#include "learn/contact.h"

namespace facemo::learn {
namespace {

namespace fs = std::filesystem;

bool IsNeutral(const Take& t) {
  return t.manifest.expression == "neutral" || t.manifest.expression.empty();
}

void RequireFolder(const fs::path& p, const char* option) {
  if (p.empty()) throw UsageError(std::string(option) + ": expected a folder");
  // A take folder where a session is wanted: say which is which.
  if (std::string(option) == "session" && fs::exists(p / "take.json"))
    throw Error(p.string() +
                ": a take folder; facemo-learn reads a session, the folder of "
                "take folders (give " +
                (p.has_parent_path() ? p.parent_path().string() : std::string(".")) + ")");
}

}  // namespace

std::vector<std::string> SpeechMarkers(const Take& t) {
  std::vector<std::string> skip = DefaultExcludedMarkers();
  const auto n = t.manifest.extra.find("normalize");
  if (n != t.manifest.extra.end() && n->is_object() && n->contains("template_mm") &&
      (*n)["template_mm"].is_object())
    for (const auto& [label, unused] : (*n)["template_mm"].items()) skip.push_back(label);
  std::vector<std::string> out;
  for (const auto& m : t.markers.labels)
    if (std::find(skip.begin(), skip.end(), m) == skip.end()) out.push_back(m);
  return out;
}

void LearnCoartOptions::Check() const {
  RequireFolder(session, "session");
  RequireFolder(out, "-o");
  CheckOption(holdout >= 0, "--holdout", holdout, "0 or more takes");
  CheckOption(min_diphone >= 1, "--min-diphone-segments", min_diphone, "1 or more");
  CheckOption(min_triphone >= 1, "--min-triphone-segments", min_triphone, "1 or more");
  if (model != "auto" && !CoartKindFromName(model))
    throw UsageError("--model: expected auto, deng2006, trajectory, window or fusion, got '" +
                     model + "'");
}

LearnCoartSummary RunLearnCoart(const LearnCoartOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out);
  const auto folders = ListTakeFolders(o.session);
  // Each neutral take twice: its lip markers (what the models are chosen on and scored by) and
  // every marker it has (what the chosen model drives in synthesis).
  std::vector<LipTake> neutral, whole;
  std::vector<std::string> all_markers, lips = o.lip_markers;
  progress.Begin("read takes", static_cast<int64_t>(folders.size()));
  for (const auto& f : folders) {
    const Take t = ReadTakeFolder(f, {.verify_checksums = true, .read_audio = false});
    if (IsNeutral(t)) {
      if (all_markers.empty()) all_markers = SpeechMarkers(t);
      if (lips.empty()) {
        for (const auto& m : DefaultLipMarkers())
          if (std::count(t.markers.labels.begin(), t.markers.labels.end(), m)) lips.push_back(m);
        if (lips.empty())
          throw Error(f.string() + ": POINT:LABELS: expected at least one of the lip markers " +
                      "UL, LL, ULL, ULR, LLL, LLR, LCL, LCR, CHIN, JAW (or give --lip-markers)");
      }
      neutral.push_back(LipTakeFromTake(t, f, lips));
      whole.push_back(LipTakeFromTake(t, f, all_markers));
    }
    progress.Advance();
  }
  progress.End();
  if (neutral.empty()) throw Error(o.session.string() + ": no neutral takes");
  if (o.holdout >= static_cast<int>(neutral.size()))
    throw Error("--holdout: expected 0.." + std::to_string(neutral.size() - 1) + " (" +
                std::to_string(neutral.size()) + " neutral takes)");
  LearnCoartSummary s;
  const std::vector<LipTake> test(neutral.end() - o.holdout, neutral.end());
  neutral.resize(neutral.size() - static_cast<size_t>(o.holdout));
  whole.resize(neutral.size());
  for (const auto& t : neutral) s.train.push_back(t.name);
  for (const auto& t : test) s.held_out.push_back(t.name);

  progress.Begin("learn the paper's model (deng2006)", 0);
  CoartFile& file = s.file;
  file.deng2006 = LearnCoarticulation(neutral, o.coart);
  file.deng2006.lip_markers = lips;
  file.deng2006.min_instances_diphone = o.min_diphone;
  file.deng2006.min_instances_triphone = o.min_triphone;
  // The lip contacts, when the lip markers have UL and LL (head frame: z up).
  if (const LipLandmarks l = LipLandmarks::Of(lips, 2, PhoneSet::kArpabet); l.Complete()) {
    file.contacts = LearnContactModel(neutral, l, {}, &s.contacts_warning);
  }
  // The kind: chosen by cross-validation on the training takes, or given.
  CoartSelection selection;
  if (o.model == "auto") {
    progress.Begin("choose the model (cross-validation over the training takes)", 0);
    selection = SelectCoartModel(neutral, o.coart, o.min_diphone, o.min_triphone);
    file.selection_folds = selection.folds;
    file.selection = selection.cv;
  } else {
    selection.kind = *CoartKindFromName(o.model);
    file.selection_folds = "given";
  }
  file.kind = selection.kind;
  if (file.kind != CoartKind::kDeng2006) {
    progress.Begin(std::string("learn the ") + CoartKindName(file.kind) + " model on " +
                       std::to_string(all_markers.size()) + " markers",
                   0);
    file.markers = all_markers;
    if (file.kind == CoartKind::kTrajectory)
      file.trajectory = LearnTrajectoryModel(whole, selection.trajectory);
    else if (file.kind == CoartKind::kWindow)
      file.window = LearnWindowModel(whole, selection.window);
    else
      file.fusion =
          LearnFusionModel(whole, selection.trajectory, selection.window, selection.fusion_kappa);
  }
  progress.End();
  if (!test.empty()) s.reconstruction = EvaluateReconstruction(file.deng2006, test);
  file.Write(folder.partial() / "coart.json");
  WriteTextFileAtomically(
      folder.partial() / "coart-card.md",
      ModelCard(file, s.train, s.held_out, s.reconstruction ? &*s.reconstruction : nullptr));
  PlotCoarticulation(file.deng2006, folder.partial() / "plots");
  folder.Commit();
  return s;
}

void LearnExpressionOptions::Check() const {
  RequireFolder(session, "session");
  RequireFolder(out, "-o");
}

ExpressionSpace RunLearnExpression(const LearnExpressionOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out);
  const auto folders = ListTakeFolders(o.session);
  if (folders.empty()) throw Error(o.session.string() + ": no take folders in it");
  std::vector<FaceTake> takes;
  progress.Begin("read takes", static_cast<int64_t>(folders.size()));
  for (const auto& f : folders) {
    takes.push_back(ReadFaceTake(f, o.exclude_markers));
    progress.Advance();
  }
  progress.End();
  const ExpressionSpace s = LearnExpressionSpace(takes, o.expression);
  s.Write(folder.partial() / "expression-space.json");
  WriteTextFileAtomically(folder.partial() / "expr-card.md", ExpressionCard(s));
  if (s.pca.components.cols() >= 3)
    PlotExpressionCurves(s, folder.partial() / "plots/expression_curves.png");
  folder.Commit();
  return s;
}

void LearnVisemesOptions::Check() const {
  RequireFolder(session, "session");
  RequireFolder(out, "-o");
}

KeyVisemes RunLearnVisemes(const LearnVisemesOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out);
  const VisemeTable table = o.table.empty() ? DefaultVisemeTable() : ReadVisemeTable(o.table);
  std::vector<FaceTake> takes;
  const auto folders = ListTakeFolders(o.session);
  progress.Begin("read takes", static_cast<int64_t>(folders.size()));
  for (const auto& f : folders) {
    const Take t = ReadTakeFolder(f, {.verify_checksums = true, .read_audio = false});
    if (IsNeutral(t)) takes.push_back(FaceTakeFromTake(t, f, {}));
    progress.Advance();
  }
  progress.End();
  if (takes.empty()) throw Error(o.session.string() + ": no neutral take folders in it");
  const KeyVisemes kv = ExtractKeyVisemes(takes, table);
  kv.Write(folder.partial() / "key-visemes.json");
  WriteTextFileAtomically(folder.partial() / "visemes.txt", FormatVisemeTable(table));
  WriteTextFileAtomically(folder.partial() / "visemes-card.md", VisemeCard(kv));
  folder.Commit();
  return kv;
}

void LearnRbfOptions::Check() const {
  RequireFolder(pairs, "pairs");
  RequireFolder(out, "-o");
}

LearnRbfSummary RunLearnRbf(const LearnRbfOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out);
  progress.Begin("fit the RBF mapping", 0);
  const PairsData p = ReadPairs(o.pairs);
  LearnRbfSummary s;
  RbfModel& m = s.model;
  m = FitRbf(p.inputs, p.outputs);
  m.markers = p.markers;
  m.blendshapes = p.blendshapes;
  m.pca_mean = p.pca_mean;
  m.pca_components = p.pca_components;
  // Baselines in the same leave-one-out: the other pairs' mean, the nearest other pair.
  const Eigen::Index n = p.inputs.cols();
  double sq_mean = 0, sq_nn = 0;
  const Eigen::VectorXd total = p.outputs.colwise().sum();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::VectorXd others = (total - p.outputs.row(i).transpose()) / double(n - 1);
    sq_mean += (others - p.outputs.row(i).transpose()).squaredNorm();
    Eigen::Index nn = -1;
    double best = 1e300;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d = (p.inputs.col(j) - p.inputs.col(i)).squaredNorm();
      if (d < best) best = d, nn = j;
    }
    sq_nn += (p.outputs.row(nn) - p.outputs.row(i)).squaredNorm();
  }
  const double cells = static_cast<double>(n * p.outputs.cols());
  s.mean_baseline_rmse = std::sqrt(sq_mean / cells);
  s.nearest_baseline_rmse = std::sqrt(sq_nn / cells);
  m.Write(folder.partial() / "rbf.json");
  WriteTextFileAtomically(folder.partial() / "rbf-card.md",
                          RbfCard(m, p, s.mean_baseline_rmse, s.nearest_baseline_rmse));
  progress.End();
  folder.Commit();
  return s;
}

}  // namespace facemo::learn
