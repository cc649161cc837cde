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
  std::string performer;  // an aligned session of neutral takes; the last performer_test held out
  int performer_test = 5;
  std::string haskins_normal, haskins_fast;       // imported Haskins F01 takes (both or neither)
  std::string xrmb;                               // imported XRMB jw11 tp005 (nine "sa")
  std::string mocha;                              // imported MOCHA fsew0_001
  std::vector<std::string> train, test, markers;  // a setting of the user's
  UnseenPolicy unseen = UnseenPolicy::kSkip;
  std::filesystem::path out;
  // Throws facemo::UsageError naming the option and what it needs.
  void Check() const;
};

struct EvalSummary {
  std::vector<SettingResult> settings;
  std::map<std::string, std::string> plot_sensor;  // setting -> the sensor of its Fig. 20 plot
};

EvalSummary RunEval(const EvalOptions& options, Progress& progress);

// OUT/summary.json, OUT/report.md, OUT/plots/SETTING.png (each written atomically).
void WriteEvalOutputs(const EvalSummary& summary, const std::filesystem::path& out);

// The method rows of every table, in order.
const std::vector<std::string>& EvalMethods();

}  // namespace facemo::eval
