// facemo-eval: synthesised against recorded trajectories, the learned co-articulation beside the
// linear, cosine and Cohen-Massaro dominance baselines (docs/eval.md). Either the standard
// settings (--performer, --haskins-normal/--haskins-fast, --xrmb, --mocha: whichever are given)
// or one setting of the user's (--train, --test, --markers). The settings live in eval/settings.h.
#include <cstdio>
#include <sstream>

#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"
#include "core/output_folder.h"
#include "eval/settings.h"

using namespace facemo;
using namespace facemo::eval;

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, ',');)
    if (!part.empty()) out.push_back(part);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli("eval",
          "Score synthesised against recorded trajectories: the learned co-articulation beside "
          "linear, cosine and Cohen-Massaro dominance baselines on the same key shapes and "
          "timing.");
  EvalOptions o;
  std::string train, test, markers, out;
  auto& app = cli.app();
  app.add_option("--performer", o.performer,
                 "an aligned session of neutral performer takes (cross-validated by sentence)");
  app.add_option("--performer-folds", o.performer_folds, "folds by sentence")
      ->capture_default_str();
  app.add_option("--learning-curve", o.learning_curve,
                 "train sizes of the performer's learning curve (none: --learning-curve 0 -> off)")
      ->capture_default_str();
  app.add_option("--learning-curve-test", o.learning_curve_test,
                 "sentences the learning curve holds out (the session's last)")
      ->capture_default_str();
  app.add_option("--haskins-normal", o.haskins_normal, "imported Haskins F01 normal-rate take");
  app.add_option("--haskins-fast", o.haskins_fast, "imported Haskins F01 fast-rate take");
  app.add_option("--xrmb", o.xrmb, "imported XRMB jw11 tp005 take (9 x 'sa')");
  app.add_option("--mocha", o.mocha, "imported MOCHA fsew0_001 take");
  app.add_option("--train", train, "your setting: train take folders, comma-separated");
  app.add_option("--test", test, "your setting: test take folders, comma-separated");
  app.add_option("--markers", markers, "your setting: sensors to score, comma-separated");
  std::string unseen = "skip";
  app.add_option("--unseen", unseen,
                 "a test phone no training phone had: skip (interpolate across), mean (the mean "
                 "key shape) or pause (the pause's key shape)")
      ->check(CLI::IsMember({"skip", "mean", "pause"}))
      ->capture_default_str();
  bool no_contacts = false;
  app.add_flag("--no-contacts", no_contacts,
               "generate the paper's and the learned models without the speaker's lip contacts "
               "(closure at P B M; docs/learn.md)");
  app.add_flag("--lip-shapes", o.lip_shapes,
               "the lip contacts with the lips' shapes at F V (on the teeth) and UW W OW "
               "(rounded) beside the closure at P B M (measured and not taken: docs/eval.md)");
  app.add_option("-o,--out", out, "output folder (summary.json, report.md, plots/)")->required();

  return cli.Run(argc, argv, [&] {
    o.unseen = unseen == "skip"   ? UnseenPolicy::kSkip
               : unseen == "mean" ? UnseenPolicy::kMeanKey
                                  : UnseenPolicy::kPauseKey;
    o.contacts = !no_contacts;
    std::erase(o.learning_curve, 0);
    o.train = Split(train), o.test = Split(test), o.markers = Split(markers);
    o.out = out;
    OutputFolder folder(o.out);  // refused when it exists and is not empty; whole or nothing
    const EvalSummary summary = RunEval(o, cli.progress());
    WriteEvalOutputs(summary, folder.partial());
    folder.Commit();
    std::printf("%s\n", (o.out / "summary.json").c_str());
    for (const auto& r : summary.settings) {
      std::string line = r.name + ":";
      for (const std::string& m : EvalMethods())
        line += " " + m + " " + FormatFixed(r.scores.at(m).rmse_mm, 3);
      LogInfo(line + " mm");
    }
  });
}
