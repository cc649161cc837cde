// Learning speed: facemo-bench-learn SESSION learns the co-articulation model, the expression
// space and the key visemes from an aligned session and prints one JSON line per step with its
// time and the process's peak RSS; the baseline is the same PCA by a full SVD (Eigen's BDCSVD)
// beside the EM-PCA the paper uses, on the pooled expression signals (the largest matrix). The
// trajectory model (learn/trajectory.h) and the window model (learn/window.h) are learned from
// the same neutral takes, and the three co-articulation models synthesise every neutral take's lip
// trajectories from its phones (real time factor = seconds of speech per second of synthesis).

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "core/take.h"
#include "core/visemes.h"
#include "learn/coart_select.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/fusion.h"
#include "learn/key_visemes.h"
#include "learn/stages.h"
#include "learn/trajectory.h"
#include "learn/window.h"

using facemo::bench::Seconds;
using namespace facemo;
using namespace facemo::learn;

namespace {

struct Session {
  std::vector<FaceTake> faces;  // every take, eyelids excluded
  std::vector<LipTake> lips;    // the neutral takes' lip markers
  std::vector<LipTake> whole;   // the neutral takes' every marker synthesis drives
};

Session ReadSession(const std::string& folder, nlohmann::json& j) {
  Session s;
  j["read_s"] = Seconds([&] {
    for (const auto& f : ListTakeFolders(folder)) {
      const Take take = ReadTakeFolder(f, {.verify_checksums = true, .read_audio = false});
      s.faces.push_back(FaceTakeFromTake(take, f, DefaultExcludedMarkers()));
      if (s.faces.back().expression == "neutral") {
        s.lips.push_back(LipTakeFromTake(take, f, DefaultLipMarkers()));
        s.whole.push_back(LipTakeFromTake(take, f, SpeechMarkers(take)));
      }
    }
  });
  int64_t frames = 0;
  for (const auto& f : s.faces) frames += f.frames.cols();
  j["takes"] = s.faces.size();
  j["neutral_takes"] = s.lips.size();
  j["frames"] = frames;
  return s;
}

std::vector<double> TimesOf(const LipTake& t) {
  std::vector<double> times(static_cast<size_t>(t.frames.cols()));
  for (size_t f = 0; f < times.size(); ++f) times[f] = static_cast<double>(f) / t.rate_hz;
  return times;
}

// Seconds to synthesise every take with `model`; its real-time factor as NAME_realtime_x.
template <typename Model>
double TimeSynthesis(const Model& model, const std::vector<LipTake>& takes, double speech_s,
                     const std::string& name, double& checksum, nlohmann::json& j) {
  const double s = Seconds([&] {
    for (const auto& t : takes) checksum += model.Synthesize(t.phones, TimesOf(t)).sum();
  });
  j[name + "_realtime_x"] = speech_s / std::max(s, 1e-9);
  return s;
}

// The co-articulation models learned from the neutral takes, and each one's synthesis of every
// neutral take from its phones at its frame times (the paper's over its own phone samples as
// key shapes).
void BenchCoarticulation(const Session& s, nlohmann::json& j) {
  CoarticulationModel coart;
  j["coart_s"] = Seconds([&] { coart = LearnCoarticulation(s.lips, CoartOptions{}); });
  TrajectoryModel trajectory;
  j["trajectory_learn_s"] =
      Seconds([&] { trajectory = LearnTrajectoryModel(s.lips, TrajectoryOptions{}); });
  // The same with minimum-generation-error targets (the variant the selection may choose).
  TrajectoryOptions mge_options;
  mge_options.mge_ridge = kTrajectoryMgeRidge;
  TrajectoryModel trajectory_mge;
  j["trajectory_mge_learn_s"] =
      Seconds([&] { trajectory_mge = LearnTrajectoryModel(s.lips, mge_options); });
  WindowModel window;
  j["window_learn_s"] = Seconds([&] { window = LearnWindowModel(s.lips, WindowOptions{}); });
  double speech_s = 0;
  int64_t synth_frames = 0;
  for (const auto& t : s.lips)
    speech_s += t.frames.cols() / t.rate_hz, synth_frames += t.frames.cols();
  double checksum = 0;
  const double deng_synth_s = Seconds([&] {
    for (const auto& t : s.lips) {
      std::vector<Eigen::VectorXd> keys;
      for (const auto& p : t.phones) {
        const auto it = coart.samples.find(p.label);
        keys.push_back(it != coart.samples.end()
                           ? it->second.mean
                           : Eigen::VectorXd::Zero(coart.pca.components.cols()));
      }
      checksum += coart.Synthesize(t.phones, keys, TimesOf(t)).sum();
    }
  });
  j["deng2006_synth_s"] = deng_synth_s;
  j["deng2006_realtime_x"] = speech_s / std::max(deng_synth_s, 1e-9);
  j["trajectory_synth_s"] = TimeSynthesis(trajectory, s.lips, speech_s, "trajectory", checksum, j);
  j["window_synth_s"] = TimeSynthesis(window, s.lips, speech_s, "window", checksum, j);
  // The fusion on every marker the takes have (the model facemo-synth uses on the performer).
  FusionModel fusion;
  j["fusion_learn_s"] = Seconds(
      [&] { fusion = LearnFusionModel(s.whole, TrajectoryOptions{}, WindowOptions{}, 0.5); });
  j["fusion_synth_s"] = TimeSynthesis(fusion, s.whole, speech_s, "fusion", checksum, j);
  FusionModel fusion_mge;
  j["fusion_mge_learn_s"] =
      Seconds([&] { fusion_mge = LearnFusionModel(s.whole, mge_options, WindowOptions{}, 0.5); });
  TimeSynthesis(fusion_mge, s.whole, speech_s, "fusion_mge", checksum, j);
  j["trajectory_contexts"] = trajectory.contexts.size();
  j["window_weights"] = window.weights.size();
  j["fusion_markers"] = s.whole.empty() ? 0 : s.whole.front().frames.rows() / 3;
  j["synth_speech_s"] = speech_s;
  j["synth_frames"] = synth_frames;
  j["synth_checksum"] = checksum;
  j["diphones"] = coart.diphones.size();
  j["triphones"] = coart.triphones.size();
  j["coart_explained"] = coart.pca.explained();
}

// The expression space and key visemes; the baseline: the expression signals' PCA by EM-PCA and
// by a full SVD, on the same matrix.
void BenchExpression(const Session& s, nlohmann::json& j) {
  ExpressionSpace expr;
  j["expr_s"] = Seconds([&] { expr = LearnExpressionSpace(s.faces); });
  std::vector<FaceTake> neutral_all;  // key visemes: neutral takes (eyelids excluded here)
  for (const auto& f : s.faces) {
    if (f.expression == "neutral") neutral_all.push_back(f);
  }
  KeyVisemes kv;
  j["visemes_s"] = Seconds([&] { kv = ExtractKeyVisemes(neutral_all, DefaultVisemeTable()); });
  Eigen::Index cols = 0;
  for (const auto& [e, curves] : expr.expressions) {
    for (const auto& c : curves) cols += c.coefficients.cols();
  }
  Eigen::MatrixXd pooled(expr.pca.mean.size(), cols);
  Eigen::Index k = 0;
  for (const auto& [e, curves] : expr.expressions) {
    for (const auto& c : curves) {
      for (Eigen::Index f = 0; f < c.coefficients.cols(); ++f, ++k) {
        const Eigen::VectorXd v = c.coefficients.col(f);
        pooled.col(k) = v.allFinite() ? expr.pca.Reconstruct(v) : expr.pca.mean;
      }
    }
  }
  // Make the matrix full rank again (the reconstruction lies in 3-D): add small noise.
  pooled += 0.05 * Eigen::MatrixXd::Random(pooled.rows(), pooled.cols());
  Pca em, svd;
  j["em_pca_s"] = Seconds([&] { em = EmPca(pooled, 3); });
  j["svd_pca_s"] = Seconds([&] { svd = SvdPca(pooled, 3); });
  j["em_svd_explained_diff"] = std::abs(em.explained() - svd.explained());
  j["pca_matrix"] = std::to_string(pooled.rows()) + " x " + std::to_string(pooled.cols());
  j["piees_explained"] = expr.pca.explained();
  j["piees_frame_accuracy"] = expr.separation.frame_accuracy;
}

}  // namespace

int main(int argc, char** argv) {
  facemo::Cli cli(
      "bench-learn",
      "Learning benchmark (see bench/run): every model of facemo-learn on an aligned "
      "session, with the SVD beside EM-PCA and every co-articulation model's synthesis; "
      "one JSON line on stdout.");
  std::string session;
  cli.app().add_option("session", session, "an aligned session folder")->required();
  return cli.Run(argc, argv, [&] {
    nlohmann::json j;
    const Session s = ReadSession(session, j);
    BenchCoarticulation(s, j);
    BenchExpression(s, j);
    j["learn_total_s"] =
        j["coart_s"].get<double>() + j["expr_s"].get<double>() + j["visemes_s"].get<double>();
    j["peak_rss_mib"] = facemo::bench::PeakRssMiB();
    std::printf("%s\n", j.dump().c_str());
  });
}
