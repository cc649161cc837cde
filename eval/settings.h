// The evaluation settings of docs/eval.md as one typed stage: EvalOptions names the recordings
// (the performer's session, the imported EMA takes, or a setting of the user's), RunEval builds
// every setting that was given (the performer's held-out split, Haskins in both directions, the
// XRMB repetitions, the two MOCHA halves pooled) and scores them; WriteEvalOutputs writes
// summary.json (docs/formats/eval-summary.md), report.md and the Fig. 20 plots.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/progress.h"
#include "eval/evaluation.h"

namespace facemo::eval {

struct EvalOptions {
  // An aligned session of neutral takes, cross-validated in performer_folds folds by sentence
  // (contiguous blocks of takes); its learning curve trains on the first N takes for each N of
  // learning_curve (those that leave learning_curve_test takes) and scores the last
  // learning_curve_test.
  std::string performer;
  int performer_folds = 5;
  std::vector<int> learning_curve = {10, 20, 40, 60};
  int learning_curve_test = 10;
  std::string haskins_normal, haskins_fast;       // imported Haskins F01 takes (both or neither)
  std::string xrmb;                               // imported XRMB jw11 tp005 (nine "sa")
  std::string mocha;                              // imported MOCHA fsew0_001
  std::vector<std::string> train, test, markers;  // a setting of the user's
  UnseenPolicy unseen = UnseenPolicy::kSkip;
  // The paper's and the learned models meet the train takes' lip contacts (learn/contact.h);
  // false: generated without them (what they do on their own).
  bool contacts = true;
  // true: the contacts add the lips' shapes at F V UW W OW to the closure (learn/contact.h).
  bool lip_shapes = false;
  std::filesystem::path out;
  // Throws facemo::UsageError naming the option and what it needs.
  void Check() const;
};

// One point of the performer's learning curve: every method's held-out RMSE (mm) after learning
// from `train` sentences, and the learned model chosen there.
struct LearningCurvePoint {
  int train = 0, test = 0;
  std::map<std::string, double> rmse_mm;
  std::string learned;
};

struct EvalSummary {
  std::vector<SettingResult> settings;
  std::vector<LearningCurvePoint> learning_curve;
  std::map<std::string, std::string> plot_sensor;  // setting -> the sensor of its Fig. 20 plot
};

EvalSummary RunEval(const EvalOptions& options, Progress& progress);

// The nine "sa" repetitions of XRMB jw11 tp005, each the take masked (Mask) to the span from the
// end of the previous "a" to the end of its own (the last to the end of the take). Throws unless
// there are nine.
std::vector<learn::LipTake> XrmbRepetitions(const learn::LipTake& take, const std::string& source);

// OUT/summary.json, OUT/report.md, OUT/plots/SETTING.png (each written atomically).
void WriteEvalOutputs(const EvalSummary& summary, const std::filesystem::path& out);

// The method rows of every table, in order.
const std::vector<std::string>& EvalMethods();

}  // namespace facemo::eval
