// facemo-learn: the models of the paper from preprocessed, aligned takes (docs/learn.md).
// Subcommands: coart, expr, visemes, rbf, rom; each parses its flags into the options of
// learn/stages.h and prints the model folder it wrote.
#include <cstdio>

#include "core/cli.h"
#include "core/numbers.h"
#include "learn/rom.h"
#include "learn/stages.h"

using namespace facemo;
using namespace facemo::learn;

int main(int argc, char** argv) {
  Cli cli("learn", "Learn the models of the paper from preprocessed, aligned takes.");
  auto& app = cli.app();
  app.require_subcommand(1);

  auto* coart = cli.AddSubcommand("coart",
                                  "co-articulation (paper Sec. IV, and the learned "
                                  "models beside it)");
  LearnCoartOptions co;
  std::string session, out;
  coart->add_option("session", session, "folder of aligned takes (facemo-align --session)")
      ->required();
  coart->add_option("-o,--out", out, "model folder to create")->required();
  coart
      ->add_option("--lip-markers", co.lip_markers,
                   "the lip markers, space or comma separated (default: whichever of UL LL ULL "
                   "ULR LLL LLR LCL LCR CHIN JAW the takes have)")
      ->delimiter(',');
  coart
      ->add_option("--model", co.model,
                   "the model synthesis uses: auto (chosen by cross-validation on the training "
                   "takes), deng2006, trajectory, window or fusion")
      ->check(CLI::IsMember({"auto", "deng2006", "trajectory", "window", "fusion"}))
      ->capture_default_str();
  coart->add_option("--holdout", co.holdout,
                    "hold out the last N neutral takes and evaluate the model on them");
  coart->add_option("--degree", co.coart.degree, "polynomial degree (default: chosen)");
  coart->add_option("--lambda", co.coart.lambda, "ridge penalty of Eq. 7-9 (default: chosen)");
  coart->add_option("--dimensions", co.coart.dimensions, "PCA dimensions")->capture_default_str();
  coart
      ->add_option("--min-diphone-segments", co.min_diphone,
                   "segments a diphone model needs to be used in synthesis")
      ->capture_default_str();
  coart
      ->add_option("--min-triphone-segments", co.min_triphone,
                   "segments a triphone model needs to be used in synthesis")
      ->capture_default_str();

  auto* expr = cli.AddSubcommand("expr", "the expression eigen-space PIEES (paper Sec. V)");
  LearnExpressionOptions eo;
  std::string expr_session, expr_out;
  expr->add_option("session", expr_session, "folder of aligned takes, all expressions")->required();
  expr->add_option("-o,--out", expr_out, "model folder to create")->required();
  expr->add_option("--exclude-markers", eo.exclude_markers,
                   "markers left out (the eyelids), space or comma separated")
      ->delimiter(',')
      ->capture_default_str();
  expr->add_option("--dimensions", eo.expression.dimensions, "PIEES dimensions")
      ->capture_default_str();

  auto* vis = cli.AddSubcommand("visemes", "key viseme shapes from the mocap (paper Sec. VI-A)");
  LearnVisemesOptions vo;
  std::string vis_session, vis_out, vis_table;
  vis->add_option("session", vis_session, "folder of aligned takes (neutral ones are used)")
      ->required();
  vis->add_option("-o,--out", vis_out, "model folder to create")->required();
  vis->add_option("--visemes", vis_table,
                  "phoneme-to-viseme table (default: docs/formats/visemes.md)");

  auto* rbf = cli.AddSubcommand("rbf", "RBF mapping from mocap to blendshape weights (Sec. VI-C)");
  LearnRbfOptions ro;
  std::string rbf_pairs, rbf_out;
  rbf->add_option("pairs", rbf_pairs, "pairs folder with the artist's weights.csv filled")
      ->required();
  rbf->add_option("-o,--out", rbf_out, "model folder to create")->required();

  auto* rom = cli.AddSubcommand(
      "rom", "the speaker's ROM calibration: displacements per ARKit shape from held poses");
  LearnRomOptions mo;
  std::string rom_take, rom_out, rom_poses, rom_table;
  rom->add_option("take", rom_take, "the normalized ROM take (its \"poses\" file: poses.lab)")
      ->required();
  rom->add_option("-o,--out", rom_out, "model folder to create")->required();
  rom->add_option("--poses", rom_poses,
                  "pose labels ('start end pose' lines) instead of the take's");
  rom->add_option("--pose-table", rom_table,
                  "pose table (docs/formats/calibration.md; default: facemo's ROM sheet)");

  return cli.Run(argc, argv, [&] {
    if (rom->parsed()) {
      mo.take = rom_take, mo.out = rom_out, mo.poses = rom_poses, mo.table = rom_table;
      const Calibration c = RunLearnRom(mo, cli.progress());
      std::printf("%s\n", rom_out.c_str());
      LogInfo(c.Summary());
    } else if (vis->parsed()) {
      vo.session = vis_session, vo.out = vis_out, vo.table = vis_table;
      const KeyVisemes kv = RunLearnVisemes(vo, cli.progress());
      std::printf("%s\n", vis_out.c_str());
      LogInfo(std::to_string(kv.visemes.size()) + " key visemes, " +
              std::to_string(kv.unseen.size()) + " classes unseen");
    } else if (rbf->parsed()) {
      ro.pairs = rbf_pairs, ro.out = rbf_out;
      const LearnRbfSummary s = RunLearnRbf(ro, cli.progress());
      std::printf("%s\n", rbf_out.c_str());
      LogInfo("RBF " + std::string(RbfKernelName(s.model.kernel)) + ": leave-one-out RMSE " +
              FormatFixed(s.model.loo_rmse, 4) + " (mean of the others " +
              FormatFixed(s.mean_baseline_rmse, 4) + ")");
    } else if (expr->parsed()) {
      eo.session = expr_session, eo.out = expr_out;
      const ExpressionSpace s = RunLearnExpression(eo, cli.progress());
      for (const auto& k : s.skipped) LogWarning("left out: " + k);
      std::printf("%s\n", expr_out.c_str());
      LogInfo("PIEES keeps " + FormatFixed(100 * s.pca.explained(), 2) +
              " % of the variance; expressions separated on " +
              FormatFixed(100 * s.separation.frame_accuracy, 1) + " % of held-out frames");
    } else if (coart->parsed()) {
      co.session = session, co.out = out;
      const LearnCoartSummary s = RunLearnCoart(co, cli.progress());
      const CoarticulationModel& m = s.file.deng2006;
      std::printf("%s\n", out.c_str());
      std::string chosen = std::string("synthesis uses ") + CoartKindName(s.file.kind);
      if (s.file.selection_folds != "given") {
        chosen += " (cross-validated:";
        for (const auto& [name, e] : s.file.selection)
          chosen += " " + name + " " + FormatFixed(e.score_mm, 3);
        chosen += " mm)";
      }
      LogInfo(chosen);
      if (!s.contacts_warning.empty())
        LogWarning("lip contacts: " + s.contacts_warning);
      else if (s.file.contacts)
        LogInfo("lip contacts: " + s.file.contacts->Describe());
      LogInfo("deng2006: PCA keeps " + FormatFixed(100 * m.pca.explained(), 2) +
              " % of the variance; " + std::to_string(m.diphones.size()) + " diphones, " +
              std::to_string(m.triphones.size()) + " triphones; degree " +
              std::to_string(m.selection.chosen_degree));
      if (const auto& e = s.reconstruction) {
        LogInfo("held out: learned " + FormatFixed(e->learned_mm, 3) + " mm, linear " +
                FormatFixed(e->linear_mm, 3) + " mm, cosine " + FormatFixed(e->cosine_mm, 3) +
                " mm RMSE");
      }
    }
  });
}
