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

int main(int argc, char** argv) {
  using namespace facemo;
  using namespace facemo::learn;
  facemo::Cli cli(
      "bench-learn",
      "Learning benchmark (see bench/run): every model of facemo-learn on an aligned "
      "session, with the SVD beside EM-PCA and every co-articulation model's synthesis; "
      "one JSON line on stdout.");
  std::string session;
  cli.app().add_option("session", session, "an aligned session folder")->required();
  return cli.Run(argc, argv, [&] {
    std::vector<FaceTake> faces;
    std::vector<LipTake> lips, whole;
    const double read_s = Seconds([&] {
      for (const auto& f : ListTakeFolders(session)) {
        const Take take = ReadTakeFolder(f, {.verify_checksums = true, .read_audio = false});
        faces.push_back(FaceTakeFromTake(take, f, DefaultExcludedMarkers()));
        if (faces.back().expression == "neutral") {
          lips.push_back(LipTakeFromTake(take, f, DefaultLipMarkers()));
          whole.push_back(LipTakeFromTake(take, f, SpeechMarkers(take)));  // what synthesis drives
        }
      }
    });
    CoarticulationModel coart;
    const double coart_s = Seconds([&] { coart = LearnCoarticulation(lips, CoartOptions{}); });
    TrajectoryModel trajectory;
    const double trajectory_s =
        Seconds([&] { trajectory = LearnTrajectoryModel(lips, TrajectoryOptions{}); });
    // The same with minimum-generation-error targets (the variant the selection may choose).
    TrajectoryOptions mge_options;
    mge_options.mge_ridge = kTrajectoryMgeRidge;
    TrajectoryModel trajectory_mge;
    const double trajectory_mge_s =
        Seconds([&] { trajectory_mge = LearnTrajectoryModel(lips, mge_options); });
    WindowModel window;
    const double window_s = Seconds([&] { window = LearnWindowModel(lips, WindowOptions{}); });
    // Synthesis of every neutral take from its phones at its frame times, by both models (the
    // paper's over its own phone samples as key shapes).
    double speech_s = 0;
    int64_t synth_frames = 0;
    for (const auto& t : lips)
      speech_s += t.frames.cols() / t.rate_hz, synth_frames += t.frames.cols();
    auto times_of = [](const LipTake& t) {
      std::vector<double> times(static_cast<size_t>(t.frames.cols()));
      for (size_t f = 0; f < times.size(); ++f) times[f] = static_cast<double>(f) / t.rate_hz;
      return times;
    };
    double checksum = 0;
    const double deng_synth_s = Seconds([&] {
      for (const auto& t : lips) {
        std::vector<Eigen::VectorXd> keys;
        for (const auto& p : t.phones) {
          const auto it = coart.samples.find(p.label);
          keys.push_back(it != coart.samples.end()
                             ? it->second.mean
                             : Eigen::VectorXd::Zero(coart.pca.components.cols()));
        }
        checksum += coart.Synthesize(t.phones, keys, times_of(t)).sum();
      }
    });
    const double trajectory_synth_s = Seconds([&] {
      for (const auto& t : lips) checksum += trajectory.Synthesize(t.phones, times_of(t)).sum();
    });
    const double window_synth_s = Seconds([&] {
      for (const auto& t : lips) checksum += window.Synthesize(t.phones, times_of(t)).sum();
    });
    // The fusion on every marker the takes have (the model facemo-synth uses on the performer).
    FusionModel fusion;
    const double fusion_s = Seconds(
        [&] { fusion = LearnFusionModel(whole, TrajectoryOptions{}, WindowOptions{}, 0.5); });
    const double fusion_synth_s = Seconds([&] {
      for (const auto& t : whole) checksum += fusion.Synthesize(t.phones, times_of(t)).sum();
    });
    FusionModel fusion_mge;
    const double fusion_mge_s =
        Seconds([&] { fusion_mge = LearnFusionModel(whole, mge_options, WindowOptions{}, 0.5); });
    const double fusion_mge_synth_s = Seconds([&] {
      for (const auto& t : whole) checksum += fusion_mge.Synthesize(t.phones, times_of(t)).sum();
    });
    ExpressionSpace expr;
    const double expr_s = Seconds([&] { expr = LearnExpressionSpace(faces); });
    std::vector<FaceTake> neutral_all;  // key visemes: neutral takes (eyelids excluded here)
    for (const auto& f : faces) {
      if (f.expression == "neutral") neutral_all.push_back(f);
    }
    KeyVisemes kv;
    const double vis_s =
        Seconds([&] { kv = ExtractKeyVisemes(neutral_all, DefaultVisemeTable()); });
    // Baseline: the expression signals' PCA by EM-PCA and by a full SVD, on the same matrix.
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
    const double em_s = Seconds([&] { em = EmPca(pooled, 3); });
    const double svd_s = Seconds([&] { svd = SvdPca(pooled, 3); });
    int64_t frames = 0;
    for (const auto& f : faces) frames += f.frames.cols();
    const nlohmann::json j = {
        {"takes", faces.size()},
        {"neutral_takes", lips.size()},
        {"frames", frames},
        {"read_s", read_s},
        {"coart_s", coart_s},
        {"trajectory_learn_s", trajectory_s},
        {"trajectory_contexts", trajectory.contexts.size()},
        {"trajectory_mge_learn_s", trajectory_mge_s},
        {"synth_speech_s", speech_s},
        {"synth_frames", synth_frames},
        {"deng2006_synth_s", deng_synth_s},
        {"deng2006_realtime_x", speech_s / std::max(deng_synth_s, 1e-9)},
        {"trajectory_synth_s", trajectory_synth_s},
        {"trajectory_realtime_x", speech_s / std::max(trajectory_synth_s, 1e-9)},
        {"window_learn_s", window_s},
        {"window_weights", window.weights.size()},
        {"window_synth_s", window_synth_s},
        {"window_realtime_x", speech_s / std::max(window_synth_s, 1e-9)},
        {"fusion_markers", whole.empty() ? 0 : whole.front().frames.rows() / 3},
        {"fusion_learn_s", fusion_s},
        {"fusion_synth_s", fusion_synth_s},
        {"fusion_realtime_x", speech_s / std::max(fusion_synth_s, 1e-9)},
        {"fusion_mge_learn_s", fusion_mge_s},
        {"fusion_mge_realtime_x", speech_s / std::max(fusion_mge_synth_s, 1e-9)},
        {"synth_checksum", checksum},
        {"expr_s", expr_s},
        {"visemes_s", vis_s},
        {"learn_total_s", coart_s + expr_s + vis_s},
        {"diphones", coart.diphones.size()},
        {"triphones", coart.triphones.size()},
        {"coart_explained", coart.pca.explained()},
        {"piees_explained", expr.pca.explained()},
        {"piees_frame_accuracy", expr.separation.frame_accuracy},
        {"pca_matrix", std::to_string(pooled.rows()) + " x " + std::to_string(pooled.cols())},
        {"em_pca_s", em_s},
        {"svd_pca_s", svd_s},
        {"em_svd_explained_diff", std::abs(em.explained() - svd.explained())},
        {"peak_rss_mib", facemo::bench::PeakRssMiB()}};
    std::printf("%s\n", j.dump().c_str());
  });
}
