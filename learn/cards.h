// The model cards (markdown) and plots facemo-learn writes beside each model: what a user reads
// first (docs/learn.md).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "learn/coart_file.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/rbf.h"

namespace facemo::learn {

// coart-card.md: the chosen model and its cross-validation, the paper's PCA, coverage, degree
// selection and (with `held_out`) the reconstruction of held-out takes.
std::string ModelCard(const CoartFile& file, const std::vector<std::string>& train,
                      const std::vector<std::string>& held_out, const ReconstructionError* e);
// plots/coart_degree_cost.png (Fig. 9) and the most frequent diphones' and triphones' weight
// curves (Figs. 5-8) into `plots`.
void PlotCoarticulation(const CoarticulationModel& m, const std::filesystem::path& plots);

std::string ExpressionCard(const ExpressionSpace& s);
void PlotExpressionCurves(const ExpressionSpace& s, const std::filesystem::path& path);
std::string VisemeCard(const KeyVisemes& kv);
// With the leave-one-out RMSE of two baselines: the other pairs' mean, the nearest other pair.
std::string RbfCard(const RbfModel& m, const PairsData& p, double mean_baseline,
                    double nearest_baseline);

}  // namespace facemo::learn
