// The retargeting solve's priors chosen by measurement: facemo-bench-retarget FACE MARKER_VERTICES
// animates the face with generated ARKit performances (fixtures/performer/arkit_performance.h,
// seeds 1-3, 12 s each at 120 Hz), takes the vertices under the markers with 0.25 mm of noise
// (synth/retarget_recovery.h) and solves with every combination of a grid of strengths. The
// chosen combination is the one of least weight RMSE among those that keep antagonistic pairs
// apart (both at most 0.1) and jawOpen correlated at least 0.9 with the truth; the recovery test
// then checks it on other seeds. Beside it in the same run: the per-frame bounded least squares
// (the baseline, no priors), its weight error, and both solves' speed (frames a second) and the
// process's peak memory. One JSON line on stdout.

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "core/face_model.h"
#include "fixtures/performer/arkit_performance.h"
#include "learn/rom.h"
#include "synth/face_fit.h"
#include "synth/retarget_recovery.h"

int main(int argc, char** argv) {
  using namespace facemo;
  facemo::Cli cli("bench-retarget",
                  "Retargeting benchmark (see bench/run): the priors' strengths chosen on "
                  "generated ARKit performances of a face; one JSON line on stdout.");
  std::string face_path, map_path;
  cli.app().add_option("face", face_path, "the face (.glb) with ARKit morph targets")->required();
  cli.app().add_option("marker_vertices", map_path, "its marker-vertex file")->required();
  std::string other_path;
  cli.app().add_option("--other-head", other_path,
                       "another person's head of the same topology: the performances solved onto "
                       "it (across identities)");
  return cli.Run(argc, argv, [&] {
    const FaceModel face = FaceModel::Load(face_path);
    const synth::MarkerVertices map = synth::ReadMarkerVertices(map_path);
    const FaceMeshGeometry g = face.Geometry(map.mesh);
    std::vector<fixtures::ArkitPerformance> perfs;
    for (uint64_t seed : {1, 2, 3})
      perfs.push_back(fixtures::GenerateArkitPerformance(12, 120, seed));
    auto run = [&](const synth::FitOptions& o) {
      synth::RecoveryResult mean;
      double worst_both = 0, worst_corr = 1;
      for (size_t i = 0; i < perfs.size(); ++i) {
        const auto r =
            synth::EvaluateRecovery(g, map, perfs[i].names, perfs[i].weights, 120, 0.25, i + 1, o);
        mean.weight_rmse += r.weight_rmse / static_cast<double>(perfs.size());
        mean.marker_rmse_mm += r.marker_rmse_mm / static_cast<double>(perfs.size());
        mean.seconds += r.seconds;
        mean.frames += r.frames;
        worst_both = std::max(worst_both, r.both_active);
        worst_corr = std::min(worst_corr, r.jaw_open_corr);
      }
      mean.both_active = worst_both;
      mean.jaw_open_corr = worst_corr;
      return mean;
    };
    auto row = [](const synth::FitOptions& o, const synth::RecoveryResult& r) {
      return nlohmann::json{{"sparsity", o.sparsity},
                            {"smoothness", o.smoothness},
                            {"symmetry", o.symmetry},
                            {"weight_rmse", r.weight_rmse},
                            {"worst_both_active", r.both_active},
                            {"worst_jaw_open_corr", r.jaw_open_corr},
                            {"marker_rmse_mm", r.marker_rmse_mm},
                            {"frames_per_s", static_cast<double>(r.frames) / r.seconds}};
    };
    synth::FitOptions plain;
    plain.priors = false;
    const synth::RecoveryResult base = run(plain);
    nlohmann::json grid = nlohmann::json::array();
    synth::FitOptions best;
    synth::RecoveryResult best_r;
    best_r.weight_rmse = 1e9;
    const std::vector<double> sparsities = {0, 0.5, 2, 8}, smoothnesses = {0, 5, 20, 80},
                              symmetries = {0, 5, 20};
    cli.progress().Begin(
        "grid", static_cast<int64_t>(sparsities.size() * smoothnesses.size() * symmetries.size()));
    for (double sp : sparsities) {
      for (double sm : smoothnesses) {
        for (double sy : symmetries) {
          synth::FitOptions o;
          o.sparsity = sp;
          o.smoothness = sm;
          o.symmetry = sy;
          const synth::RecoveryResult r = run(o);
          grid.push_back(row(o, r));
          if (r.both_active <= 0.1 && r.jaw_open_corr >= 0.9 &&
              r.weight_rmse < best_r.weight_rmse) {
            best = o;
            best_r = r;
          }
          cli.progress().Advance();
        }
      }
    }
    cli.progress().End();
    const synth::RecoveryResult defaults = run(synth::FitOptions{});
    // The solve before ADMM, on the same performances: block Gauss-Seidel over the frames.
    synth::FitOptions gs;
    gs.solver = synth::SpacetimeSolver::kGaussSeidel;
    const synth::RecoveryResult gauss_seidel = run(gs);
    // ADMM's portable steps (what a processor without AVX2 and FMA runs).
    synth::FitOptions portable;
    portable.vectorized = false;
    const synth::RecoveryResult portable_r = run(portable);
    // Across identities (with --other-head): the performances of this face solved onto the
    // other, by the head's shapes at its marked vertices (the similarity, the warp) and by a ROM
    // calibration of this face (the sheet acted at 85-100 %, 0.25 mm noise).
    nlohmann::json cross = nlohmann::json::object();
    if (!other_path.empty()) {
      const FaceModel other_face = FaceModel::Load(other_path);
      const FaceMeshGeometry other = other_face.Geometry(map.mesh);
      std::vector<TimedLabel> poses;
      const synth::KnownPerformance rom = synth::ActedRom(
          learn::DefaultRomPoses(), fixtures::ArkitBlendshapeNames(), 120, 5, &poses);
      std::vector<std::string> labels;
      Eigen::VectorXd rest;
      const Eigen::MatrixXd rom_markers =
          synth::PerformedMarkers(g, map, rom, 0.25, 6, &labels, &rest);
      const learn::Calibration cal = learn::LearnCalibration(
          synth::AsTrajectories(labels, rom_markers, 120), poses, learn::DefaultRomPoses(), "ROM");
      auto cross_run = [&](const char* name, const synth::FitOptions& o, bool calibrated) {
        synth::RecoveryResult mean;
        for (size_t i = 0; i < perfs.size(); ++i) {
          const synth::KnownPerformance truth{perfs[i].names, perfs[i].weights, 120};
          synth::RecoveryResult r;
          if (calibrated) {
            const Eigen::MatrixXd take =
                synth::PerformedMarkers(g, map, truth, 0.25, i + 1, &labels, &rest);
            const synth::FaceFit fit =
                synth::PrepareCalibratedFit(cal, other.target_names, labels, o);
            const auto start = std::chrono::steady_clock::now();
            const Eigen::MatrixXd w = synth::FitFaceWeights(fit, take, 120);
            r = synth::ScoreRecovery(fit, w, truth);
            r.seconds =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          } else {
            r = synth::EvaluateRecovery(g, map, other, map, truth, 0.25, i + 1, o);
          }
          mean.weight_rmse += r.weight_rmse / static_cast<double>(perfs.size());
          mean.unused_max = std::max(mean.unused_max, r.unused_max);
          mean.seconds += r.seconds;
          mean.frames += r.frames;
        }
        cross[name] = {{"weight_rmse", mean.weight_rmse},
                       {"unused_max", mean.unused_max},
                       {"frames_per_s", static_cast<double>(mean.frames) / mean.seconds}};
      };
      synth::FitOptions warp;
      warp.transfer = synth::RestTransfer::kWarp;
      cross_run("similarity_gauss_seidel", gs, false);
      cross_run("similarity", synth::FitOptions{}, false);
      cross_run("warp", warp, false);
      cross_run("rom_calibration", synth::FitOptions{}, true);
      cross["other_head"] = other_path;
    }
    nlohmann::json out = {{"benchmark", "retarget"},
                          {"face", face_path},
                          {"performances", "seeds 1-3, 12 s at 120 Hz, 0.25 mm noise"},
                          {"chosen", row(best, best_r)},
                          {"defaults", row(synth::FitOptions{}, defaults)},
                          {"baseline_no_priors", row(plain, base)},
                          {"gauss_seidel", row(gs, gauss_seidel)},
                          {"admm_portable", row(portable, portable_r)},
                          {"cross_identity", cross},
                          {"grid", grid},
                          {"peak_rss_mib", bench::PeakRssMiB()}};
    std::printf("%s\n", out.dump().c_str());
  });
}
