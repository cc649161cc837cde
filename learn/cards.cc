#include "learn/cards.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/plot.h"

namespace facemo::learn {
namespace {

namespace fs = std::filesystem;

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
  panel.xlabel = "normalized time t";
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
  PlotPanel cv{"cross-validated weight error; chosen n = " + std::to_string(s.chosen_degree) +
                   ", lambda = " + FormatFixed(s.chosen_lambda, 5) + " (" + s.rule + ")",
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

}  // namespace

std::string ModelCard(const CoartFile& file, const std::vector<std::string>& train,
                      const std::vector<std::string>& held_out, const ReconstructionError* e) {
  const CoarticulationModel& m = file.deng2006;
  std::ostringstream o;
  o << "# Co-articulation model card\n\n";
  o << "## The model synthesis uses: " << CoartKindName(file.kind) << "\n\n";
  if (file.selection_folds == "given") {
    o << "Chosen by the user (--model).";
  } else {
    o << "Chosen by cross-validation on the training takes (" << file.selection_folds
      << "), the lowest held-out score of the lip markers (sqrt(position MSE + (10 ms x velocity "
         "RMSE)^2): of two that place the lips equally well, the one that does not jitter):\n\n"
         "| candidate | held-out RMSE (mm) | velocity RMSE (mm/s) | score (mm) "
         "|\n|---|---|---|---|\n";
    for (const auto& [name, score] : file.selection)
      o << "| " << name << " | " << FormatFixed(score.rmse_mm, 3) << " | "
        << FormatFixed(score.velocity_rmse_mm_s, 1) << " | " << FormatFixed(score.score_mm, 3)
        << " |\n";
  }
  if (file.kind != CoartKind::kDeng2006) {
    o << "\nThe " << CoartKindName(file.kind)
      << " model was then learned from every training take on the " << file.markers.size()
      << " markers that move with speech (every marker of the takes but the rigid head markers and "
         "the eyelids), so that it drives the face; the other markers take the paper's model over "
         "the key visemes.\n";
  }
  o << "\n## The paper's model (deng2006)\n\n";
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

void PlotCoarticulation(const CoarticulationModel& m, const std::filesystem::path& plots) {
  PlotDegreeCost(m.selection, plots / "coart_degree_cost.png");
  std::vector<const CurveModel*> top;
  for (const auto& [k, c] : m.diphones) top.push_back(&c);
  std::sort(top.begin(), top.end(), [](auto* a, auto* b) { return a->instances > b->instances; });
  for (size_t i = 0; i < std::min<size_t>(4, top.size()); ++i) {
    PlotCurves(*top[i],
               plots / ("coart_diphone_" + top[i]->phones[0] + "_" + top[i]->phones[1] + ".png"));
  }
  top.clear();
  for (const auto& [k, c] : m.triphones) top.push_back(&c);
  std::sort(top.begin(), top.end(), [](auto* a, auto* b) { return a->instances > b->instances; });
  for (size_t i = 0; i < std::min<size_t>(2, top.size()); ++i) {
    PlotCurves(*top[i], plots / ("coart_triphone_" + top[i]->phones[0] + "_" + top[i]->phones[1] +
                                 "_" + top[i]->phones[2] + ".png"));
  }
}

}  // namespace facemo::learn
