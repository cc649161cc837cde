// facemo-learn: the models of the paper from preprocessed, aligned takes. Subcommands:
//   coart SESSION -o DIR   co-articulation curves (Sec. IV): coart.json, a model card, plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"
#include "core/plot.h"
#include "core/take.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/rbf.h"

namespace fs = std::filesystem;
using namespace facemo;
using namespace facemo::learn;

namespace {

// The output folder is built under DIR.partial and renamed when complete.
struct OutputFolder {
  fs::path final_path, partial;
  explicit OutputFolder(const fs::path& p) : final_path(p), partial(p.string() + ".partial") {
    if (fs::exists(final_path) && !fs::is_empty(final_path)) {
      throw UsageError(final_path.string() + ": exists and is not empty (nothing is overwritten)");
    }
    fs::remove_all(partial);
    fs::create_directories(partial / "plots");
  }
  void Commit() {
    if (fs::exists(final_path)) fs::remove(final_path);  // empty
    fs::rename(partial, final_path);
    committed = true;
  }
  // A run that fails leaves nothing behind.
  ~OutputFolder() {
    if (!committed) {
      std::error_code ec;
      fs::remove_all(partial, ec);
    }
  }
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  bool committed = false;
};

// A plot that cannot be drawn is reported; the model is still written.
void DrawOrWarn(const fs::path& path, const Plot& plot) {
  try {
    WritePlot(path, plot);
  } catch (const std::exception& e) {
    LogWarning(FormatErrorChain(e));
  }
}

void PlotCurves(const CurveModel& m, const fs::path& path) {
  Plot plot;
  PlotPanel panel;
  std::string name;
  for (const auto& p : m.phones) name += (name.empty() ? "" : "-") + p;
  panel.title = (m.phones.size() == 2 ? "diphone " : "triphone ") + name + ": " +
                std::to_string(m.instances) + " segments, weight curves with NNLS weights";
  panel.xlabel = "normalised time t";
  panel.ylabel = "weight";
  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c"};
  for (size_t p = 0; p < m.phones.size(); ++p) {
    PlotSeries pts;
    pts.title = "W(" + m.phones[p] + ")";
    pts.style = PlotSeries::Style::kPoints;
    pts.color = colors[p];
    for (size_t i = 0; i < m.t.size(); ++i) {
      pts.x.push_back(m.t[i]);
      pts.y.push_back(m.weights[i](static_cast<Eigen::Index>(p)));
    }
    PlotSeries curve;
    curve.title = "F(" + m.phones[p] + ")";
    curve.color = colors[p];
    curve.width = 2.5;
    for (int k = 0; k <= 100; ++k) {
      curve.x.push_back(k / 100.0);
      curve.y.push_back(m.Weight(static_cast<int>(p), k / 100.0));
    }
    panel.series.push_back(std::move(pts));
    panel.series.push_back(std::move(curve));
  }
  plot.panels.push_back(std::move(panel));
  DrawOrWarn(path, plot);
}

void PlotDegreeCost(const DegreeSelection& s, const fs::path& path) {
  Plot plot;
  PlotPanel cost{"Eq. 7-9 cost C(n) on the training data", "degree n", "C(n)", {}, true, {}};
  PlotPanel cv{"cross-validated weight error (chosen: n = " + std::to_string(s.chosen_degree) +
                   ", lambda = " + FormatFixed(s.chosen_lambda, 5) + ")",
               "degree n",
               "squared error",
               {},
               true,
               {}};
  for (size_t l = 0; l < s.lambdas.size(); ++l) {
    PlotSeries a, b;
    a.title = b.title = "lambda = " + FormatFixed(s.lambdas[l], 5);
    a.style = b.style = PlotSeries::Style::kLinesPoints;
    for (size_t d = 0; d < s.degrees.size(); ++d) {
      a.x.push_back(s.degrees[d]);
      a.y.push_back(s.cost[l][d]);
      b.x.push_back(s.degrees[d]);
      b.y.push_back(s.cv_error[l][d]);
    }
    cost.series.push_back(a);
    cv.series.push_back(b);
  }
  plot.panels = {cost, cv};
  DrawOrWarn(path, plot);
}

std::string ModelCard(const CoarticulationModel& m, const std::vector<std::string>& train,
                      const std::vector<std::string>& held_out, const ReconstructionError* e) {
  std::ostringstream o;
  o << "# Co-articulation model card\n\n";
  o << "Learned from " << m.neutral_takes << " neutral takes (" << m.frames << " frames) of the "
    << m.lip_markers.size() << " lip markers";
  for (const auto& l : m.lip_markers) o << " " << l;
  o << ".\n\n## PCA (EM-PCA, " << m.pca.iterations << " iterations)\n";
  o << "Kept " << m.pca.components.cols() << " of " << m.pca.mean.size()
    << " dimensions: " << FormatFixed(100 * m.pca.explained(), 2)
    << " % of the variance (the paper: 97.5 %).\n";
  o << "Per component:";
  for (Eigen::Index i = 0; i < m.pca.variances.size(); ++i) {
    o << " " << FormatFixed(100 * m.pca.variances(i) / m.pca.total_variance, 2) << " %";
  }
  o << "\n\n## Coverage\n";
  o << m.samples.size() << " phones with samples, " << m.diphones.size() << " diphones, "
    << m.triphones.size() << " triphones.\n\n";
  auto histogram = [&](const std::map<std::string, CurveModel>& models, const char* what) {
    int once = 0, few = 0, many = 0;
    for (const auto& [k, c] : models) (c.instances == 1 ? once : c.instances < 5 ? few : many)++;
    o << "- " << what << ": " << once << " seen once, " << few << " seen 2-4 times, " << many
      << " seen 5 or more times\n";
  };
  histogram(m.diphones, "diphones");
  histogram(m.triphones, "triphones");
  std::vector<const CurveModel*> top;
  for (const auto& [k, c] : m.diphones) top.push_back(&c);
  std::sort(top.begin(), top.end(), [](auto* a, auto* b) { return a->instances > b->instances; });
  o << "\nMost frequent diphones (segments, weight RMSE, NNLS frame RMSE):\n\n";
  o << "| diphone | segments | weight RMSE | frame RMSE |\n|---|---|---|---|\n";
  for (size_t i = 0; i < std::min<size_t>(15, top.size()); ++i) {
    o << "| " << top[i]->phones[0] << " " << top[i]->phones[1] << " | " << top[i]->instances
      << " | " << FormatFixed(top[i]->weight_rmse, 3) << " | " << FormatFixed(top[i]->frame_rmse, 3)
      << " |\n";
  }
  o << "\nAny diphone not listed in coart.json falls back to cosine interpolation; any triphone "
       "not listed falls back to its diphones.\n";
  o << "\n## Degree selection (Eq. 7-9)\n\n";
  const auto& s = m.selection;
  o << "| lambda |";
  for (int d : s.degrees) o << " n=" << d << " |";
  o << "\n|---|";
  for (size_t d = 0; d < s.degrees.size(); ++d) o << "---|";
  o << "\n";
  for (size_t l = 0; l < s.lambdas.size(); ++l) {
    o << "| C(n), " << FormatFixed(s.lambdas[l], 5) << " |";
    for (size_t d = 0; d < s.degrees.size(); ++d) o << " " << FormatFixed(s.cost[l][d], 3) << " |";
    o << "\n";
  }
  for (size_t l = 0; l < s.lambdas.size(); ++l) {
    o << "| CV, " << FormatFixed(s.lambdas[l], 5) << " |";
    for (size_t d = 0; d < s.degrees.size(); ++d) {
      o << " " << FormatFixed(s.cv_error[l][d], 3) << " |";
    }
    o << "\n";
  }
  o << "\nChosen: degree " << s.chosen_degree << ", lambda " << FormatFixed(s.chosen_lambda, 5)
    << " (" << s.rule << "; the paper chose n = 3).\n";
  if (e != nullptr) {
    o << "\n## Held-out sentences\n\n";
    o << "Takes:";
    for (const auto& h : held_out) o << " " << h;
    o << " (" << e->frames
      << " frames, from the first to the last phone middle). Their own "
         "phoneme samples joined by:\n\n";
    o << "| method | RMSE, 5-D coefficients | RMSE, lip marker positions (mm) |\n|---|---|---|\n";
    o << "| learned curves (Algorithm 1) | " << FormatFixed(e->learned_coeff, 3) << " | "
      << FormatFixed(e->learned_mm, 3) << " |\n";
    o << "| linear interpolation | " << FormatFixed(e->linear_coeff, 3) << " | "
      << FormatFixed(e->linear_mm, 3) << " |\n";
    o << "| cosine interpolation | " << FormatFixed(e->cosine_coeff, 3) << " | "
      << FormatFixed(e->cosine_mm, 3) << " |\n";
    o << "\nSegments synthesised: " << e->stats.triphones << " triphones, " << e->stats.diphones
      << " diphones, " << e->stats.cosine << " cosine fallbacks.\n";
  }
  o << "\nTraining takes:";
  for (const auto& t : train) o << " " << t;
  o << "\n\nPlots: plots/coart_degree_cost.png (Fig. 9), plots/coart_*.png weight curves "
       "(Figs. 5-8).\n";
  return o.str();
}

void PlotExpressionCurves(const ExpressionSpace& s, const fs::path& path) {
  const std::map<std::string, std::string> colors = {
      {"happy", "#2ca02c"}, {"angry", "#d62728"}, {"sad", "#1f77b4"}};
  Plot plot;
  plot.panel_height_px = 420;
  for (auto [a, b] : {std::pair{0, 1}, std::pair{0, 2}}) {
    PlotPanel panel;
    panel.title = "expression curves in the PIEES (every expressive take), PC" +
                  std::to_string(a + 1) + " against PC" + std::to_string(b + 1);
    panel.xlabel = "PC" + std::to_string(a + 1);
    panel.ylabel = "PC" + std::to_string(b + 1);
    for (const auto& [name, curves] : s.expressions) {
      PlotSeries ser;
      ser.title = name;
      auto c = colors.find(name);
      if (c != colors.end()) ser.color = c->second;
      ser.width = 1.0;
      for (const auto& curve : curves) {
        for (Eigen::Index f = 0; f < curve.coefficients.cols(); ++f) {
          ser.x.push_back(curve.coefficients(a, f));
          ser.y.push_back(curve.coefficients(b, f));
        }
        ser.x.push_back(std::nan(""));  // a break between takes
        ser.y.push_back(std::nan(""));
      }
      panel.series.push_back(std::move(ser));
    }
    plot.panels.push_back(std::move(panel));
  }
  DrawOrWarn(path, plot);
}

std::string ExpressionCard(const ExpressionSpace& s) {
  std::ostringstream o;
  o << "# Expression space (PIEES) model card\n\n";
  int takes = 0;
  for (const auto& [n, c] : s.expressions) takes += static_cast<int>(c.size());
  o << takes << " expressive takes warped phone by phone onto the neutral take of their sentence, "
    << s.markers.size() << " markers (eyelids and other excluded markers left out).\n\n";
  o << "## PCA of the PIEMS (EM-PCA, " << s.pca.iterations << " iterations)\n";
  o << "Kept " << s.pca.components.cols()
    << " dimensions: " << FormatFixed(100 * s.pca.explained(), 2)
    << " % of the variance (the paper: 86.5 %). Per component:";
  for (Eigen::Index i = 0; i < s.pca.variances.size(); ++i) {
    o << " " << FormatFixed(100 * s.pca.variances(i) / s.pca.total_variance, 2) << " %";
  }
  o << "\n\n## Separation of the expressions\n";
  o << "Frames of each sentence classified by the nearest expression mean (Mahalanobis, pooled "
       "covariance) learned from the other sentences ("
    << s.separation.sentences << " sentences): **"
    << FormatFixed(100 * s.separation.frame_accuracy, 1) << " %** correct (chance "
    << FormatFixed(100.0 / std::max<size_t>(1, s.expressions.size()), 1)
    << " %). Fisher ratio (between / within): " << FormatFixed(s.separation.fisher_ratio, 2)
    << ".\n\n";
  o << "| expression | takes | mean in the PIEES |\n|---|---|---|\n";
  for (const auto& [name, curves] : s.expressions) {
    o << "| " << name << " | " << curves.size() << " |";
    auto m = s.separation.means.find(name);
    if (m != s.separation.means.end()) {
      o << " " << FormatFixed(m->second(0), 2) << ", " << FormatFixed(m->second(1), 2) << ", "
        << FormatFixed(m->second(2), 2);
    }
    o << " |\n";
  }
  if (!s.skipped.empty()) {
    o << "\n## Takes left out\n";
    for (const auto& k : s.skipped) o << "- " << k << "\n";
  }
  o << "\nPlot: plots/expression_curves.png (Figs. 12-13).\n";
  return o.str();
}

std::string VisemeCard(const KeyVisemes& kv) {
  std::ostringstream o;
  o << "# Key visemes card\n\n";
  o << "Key shapes of " << kv.visemes.size()
    << " viseme classes from the neutral takes: the mean "
       "marker configuration at the middle of the class's phones ("
    << kv.markers.size()
    << " markers; table: visemes.txt, editable, then rerun with --visemes).\n\n";
  o << "| class | phones seen | samples | spread (RMS mm per marker) | medoid frame |\n"
       "|---|---|---|---|---|\n";
  for (const auto& cls : kv.table.classes) {
    auto it = kv.visemes.find(cls);
    if (it == kv.visemes.end()) continue;
    const auto& v = it->second;
    std::string phones;
    for (const auto& p : v.phones) phones += (phones.empty() ? "" : " ") + p;
    o << "| " << cls << " | " << phones << " | " << v.samples << " | "
      << FormatFixed(v.spread_mm, 2) << " | " << v.medoid_take << " #" << v.medoid_frame << " |\n";
  }
  if (!kv.unseen.empty()) {
    o << "\nClasses never seen (synthesis cannot use them):";
    for (const auto& u : kv.unseen) o << " " << u;
    o << "\n";
  }
  return o.str();
}

std::string RbfCard(const RbfModel& m, const PairsData& p, double mean_baseline,
                    double nearest_baseline) {
  std::ostringstream o;
  o << "# RBF mapping card\n\n";
  o << p.ids.size() << " mocap-weight pairs, " << p.inputs.rows() << " PCA coefficients in, "
    << m.blendshapes.size() << " blendshape weights out.\n\n";
  o << "Chosen by exact leave-one-out error: kernel " << RbfKernelName(m.kernel) << ", scale "
    << FormatFixed(m.scale, 3) << ", lambda " << m.lambda << ".\n\n";
  o << "| predictor | leave-one-out RMSE of the weights |\n|---|---|\n";
  o << "| RBF (chosen) | " << FormatFixed(m.loo_rmse, 4) << " |\n";
  o << "| nearest training pair | " << FormatFixed(nearest_baseline, 4) << " |\n";
  o << "| mean of the other pairs | " << FormatFixed(mean_baseline, 4) << " |\n\n";
  o << "Best settings per kernel:\n\n| kernel | scale (x median distance) | lambda | LOO RMSE |\n"
       "|---|---|---|---|\n";
  for (RbfKernel k :
       {RbfKernel::kGaussian, RbfKernel::kMultiquadric, RbfKernel::kInverseMultiquadric}) {
    const RbfCandidate* best = nullptr;
    for (const auto& c : m.candidates) {
      if (c.kernel == k && (!best || c.loo_rmse < best->loo_rmse)) best = &c;
    }
    if (best) {
      o << "| " << RbfKernelName(k) << " | " << best->scale << " | " << best->lambda << " | "
        << FormatFixed(best->loo_rmse, 4) << " |\n";
    }
  }
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli("learn", "Learn the models of the paper from preprocessed, aligned takes.");
  auto& app = cli.app();
  app.require_subcommand(1);
  app.fallthrough();  // --quiet, --progress, ... after the subcommand too
  auto* coart = app.add_subcommand("coart", "co-articulation curves (paper Sec. IV)");
  std::string session, out;
  std::vector<std::string> lips = DefaultLipMarkers();
  int holdout = 0;
  CoartOptions o;
  coart->add_option("session", session, "folder of aligned takes (facemo-align --session)")
      ->required();
  coart->add_option("-o,--out", out, "model folder to create")->required();
  coart->add_option("--lip-markers", lips, "the lip markers")->capture_default_str();
  coart->add_option("--holdout", holdout,
                    "hold out the last N neutral takes and evaluate the model on them");
  coart->add_option("--degree", o.degree, "polynomial degree (default: chosen)");
  coart->add_option("--lambda", o.lambda, "ridge penalty of Eq. 7-9 (default: chosen)");
  coart->add_option("--dimensions", o.dimensions, "PCA dimensions")->capture_default_str();
  int min_di = 2, min_tri = 3;
  coart
      ->add_option("--min-diphone-segments", min_di,
                   "segments a diphone model needs to be used in synthesis")
      ->capture_default_str();
  coart
      ->add_option("--min-triphone-segments", min_tri,
                   "segments a triphone model needs to be used in synthesis")
      ->capture_default_str();

  auto* expr = app.add_subcommand("expr", "the expression eigen-space PIEES (paper Sec. V)");
  std::string expr_session, expr_out;
  std::vector<std::string> exclude = DefaultExcludedMarkers();
  ExpressionOptions eo;
  expr->add_option("session", expr_session, "folder of aligned takes, all expressions")->required();
  expr->add_option("-o,--out", expr_out, "model folder to create")->required();
  expr->add_option("--exclude-markers", exclude, "markers left out (the eyelids)")
      ->capture_default_str();
  expr->add_option("--dimensions", eo.dimensions, "PIEES dimensions")->capture_default_str();

  auto* vis = app.add_subcommand("visemes", "key viseme shapes from the mocap (paper Sec. VI-A)");
  std::string vis_session, vis_out, vis_table;
  vis->add_option("session", vis_session, "folder of aligned takes (neutral ones are used)")
      ->required();
  vis->add_option("-o,--out", vis_out, "model folder to create")->required();
  vis->add_option("--visemes", vis_table,
                  "phoneme-to-viseme table (default: docs/formats/visemes.md)");
  auto* rbf = app.add_subcommand("rbf", "RBF mapping from mocap to blendshape weights (Sec. VI-C)");
  std::string rbf_pairs, rbf_out;
  rbf->add_option("pairs", rbf_pairs, "pairs folder with the artist's weights.csv filled")
      ->required();
  rbf->add_option("-o,--out", rbf_out, "model folder to create")->required();

  return cli.Run(argc, argv, [&] {
    if (vis->parsed()) {
      OutputFolder folder(vis_out);
      const VisemeTable table =
          vis_table.empty() ? DefaultVisemeTable() : ReadVisemeTable(vis_table);
      std::vector<FaceTake> takes;
      for (const auto& f : ListTakeFolders(vis_session)) {
        const Take t = ReadTakeFolder(f, {.verify_checksums = true, .read_audio = false});
        if (t.manifest.expression == "neutral" || t.manifest.expression.empty()) {
          takes.push_back(FaceTakeFromTake(t, f, {}));
        }
      }
      if (takes.empty()) throw Error(vis_session + ": no neutral take folders in it");
      const KeyVisemes kv = ExtractKeyVisemes(takes, table);
      kv.Write(folder.partial / "key-visemes.json");
      WriteTextFileAtomically(folder.partial / "visemes.txt", FormatVisemeTable(table));
      WriteTextFileAtomically(folder.partial / "visemes-card.md", VisemeCard(kv));
      folder.Commit();
      std::printf("%s\n", vis_out.c_str());
      LogInfo(std::to_string(kv.visemes.size()) + " key visemes, " +
              std::to_string(kv.unseen.size()) + " classes unseen");
      return;
    }
    if (rbf->parsed()) {
      OutputFolder folder(rbf_out);
      const PairsData p = ReadPairs(rbf_pairs);
      RbfModel m = FitRbf(p.inputs, p.outputs);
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
      m.Write(folder.partial / "rbf.json");
      WriteTextFileAtomically(folder.partial / "rbf-card.md",
                              RbfCard(m, p, std::sqrt(sq_mean / cells), std::sqrt(sq_nn / cells)));
      folder.Commit();
      std::printf("%s\n", rbf_out.c_str());
      LogInfo("RBF " + std::string(RbfKernelName(m.kernel)) + ": leave-one-out RMSE " +
              FormatFixed(m.loo_rmse, 4) + " (mean of the others " +
              FormatFixed(std::sqrt(sq_mean / cells), 4) + ")");
      return;
    }
    if (expr->parsed()) {
      OutputFolder folder(expr_out);
      const auto folders = ListTakeFolders(expr_session);
      if (folders.empty()) throw Error(expr_session + ": no take folders in it");
      std::vector<FaceTake> takes;
      cli.progress().Begin("read takes", static_cast<int64_t>(folders.size()));
      for (const auto& f : folders) {
        takes.push_back(ReadFaceTake(f, exclude));
        cli.progress().Advance();
      }
      cli.progress().End();
      const ExpressionSpace s = LearnExpressionSpace(takes, eo);
      s.Write(folder.partial / "expression-space.json");
      WriteTextFileAtomically(folder.partial / "expr-card.md", ExpressionCard(s));
      if (s.pca.components.cols() >= 3) {
        PlotExpressionCurves(s, folder.partial / "plots/expression_curves.png");
      }
      folder.Commit();
      for (const auto& k : s.skipped) LogWarning("left out: " + k);
      std::printf("%s\n", expr_out.c_str());
      LogInfo("PIEES keeps " + FormatFixed(100 * s.pca.explained(), 2) +
              " % of the variance; expressions separated on " +
              FormatFixed(100 * s.separation.frame_accuracy, 1) + " % of held-out frames");
      return;
    }
    if (coart->parsed()) {
      OutputFolder folder(out);
      const auto folders = ListTakeFolders(session);
      std::vector<LipTake> neutral;
      cli.progress().Begin("read takes", static_cast<int64_t>(folders.size()));
      for (const auto& f : folders) {
        const Take t = ReadTakeFolder(f, {.verify_checksums = true, .read_audio = false});
        if (t.manifest.expression == "neutral" || t.manifest.expression.empty()) {
          neutral.push_back(LipTakeFromTake(t, f, lips));
        }
        cli.progress().Advance();
      }
      cli.progress().End();
      if (neutral.empty()) throw Error(session + ": no neutral takes");
      if (holdout < 0 || holdout >= static_cast<int>(neutral.size())) {
        throw UsageError("--holdout: expected 0.." + std::to_string(neutral.size() - 1));
      }
      std::vector<LipTake> test(neutral.end() - holdout, neutral.end());
      neutral.resize(neutral.size() - static_cast<size_t>(holdout));
      cli.progress().Begin("learn", 0);
      CoarticulationModel m = LearnCoarticulation(neutral, o);
      m.lip_markers = lips;
      m.min_instances_diphone = min_di;
      m.min_instances_triphone = min_tri;
      cli.progress().End();
      m.Write(folder.partial / "coart.json");
      std::vector<std::string> train_names, test_names;
      for (const auto& t : neutral) train_names.push_back(t.name);
      for (const auto& t : test) test_names.push_back(t.name);
      std::optional<ReconstructionError> e;
      if (!test.empty()) e = EvaluateReconstruction(m, test);
      WriteTextFileAtomically(folder.partial / "coart-card.md",
                              ModelCard(m, train_names, test_names, e ? &*e : nullptr));
      PlotDegreeCost(m.selection, folder.partial / "plots/coart_degree_cost.png");
      std::vector<const CurveModel*> top;
      for (const auto& [k, c] : m.diphones) top.push_back(&c);
      std::sort(top.begin(), top.end(),
                [](auto* a, auto* b) { return a->instances > b->instances; });
      for (size_t i = 0; i < std::min<size_t>(4, top.size()); ++i) {
        PlotCurves(*top[i], folder.partial / ("plots/coart_diphone_" + top[i]->phones[0] + "_" +
                                              top[i]->phones[1] + ".png"));
      }
      top.clear();
      for (const auto& [k, c] : m.triphones) top.push_back(&c);
      std::sort(top.begin(), top.end(),
                [](auto* a, auto* b) { return a->instances > b->instances; });
      for (size_t i = 0; i < std::min<size_t>(2, top.size()); ++i) {
        PlotCurves(*top[i],
                   folder.partial / ("plots/coart_triphone_" + top[i]->phones[0] + "_" +
                                     top[i]->phones[1] + "_" + top[i]->phones[2] + ".png"));
      }
      folder.Commit();
      std::printf("%s\n", out.c_str());
      LogInfo("PCA keeps " + FormatFixed(100 * m.pca.explained(), 2) + " % of the variance; " +
              std::to_string(m.diphones.size()) + " diphones, " +
              std::to_string(m.triphones.size()) + " triphones; degree " +
              std::to_string(m.selection.chosen_degree));
      if (e) {
        LogInfo("held out: learned " + FormatFixed(e->learned_mm, 3) + " mm, linear " +
                FormatFixed(e->linear_mm, 3) + " mm, cosine " + FormatFixed(e->cosine_mm, 3) +
                " mm RMSE");
      }
    }
  });
}
