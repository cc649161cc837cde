// facemo-clean speed: gap filling of a long synthetic take (40 markers at 120 Hz: 9 rigid head
// markers riding a moving head, 31 face markers driven by 6 smooth latent motions, 0.25 mm noise)
// with random gaps of 1-60 frames over about 2 % of the samples. The automatic choice (every
// method tried on hidden frames around each gap) beside the single methods it chooses from; the
// spline alone is the simple baseline (what a vendor's default fill does).
//   facemo-bench-clean auto|pca|spline [--minutes M]
// One JSON line per run: seconds, gaps and filled samples per second, RMS error against the
// truth, peak RSS.

#include <chrono>
#include <cmath>
#include <iostream>
#include <random>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "preprocess/clean.h"

int main(int argc, char** argv) {
  facemo::Cli cli("bench-clean", "facemo-clean benchmark (see bench/run).");
  std::string mode;
  double minutes = 2.0;
  cli.app()
      .add_option("mode", mode, "auto, pca or spline")
      ->required()
      ->check(CLI::IsMember({"auto", "pca", "spline"}));
  cli.app().add_option("--minutes", minutes, "length of the take")->capture_default_str();
  return cli.Run(argc, argv, [&] {
    using facemo::preprocess::FillMethod;
    const double rate = 120.0;
    const int64_t frames = static_cast<int64_t>(minutes * 60 * rate);
    facemo::preprocess::CleanOptions o;
    o.method = mode == "auto"  ? FillMethod::kAuto
               : mode == "pca" ? FillMethod::kPca
                               : FillMethod::kSpline;
    facemo::MarkerTrajectories truth;
    truth.labels = o.rigid_markers;
    for (int k = 0; k < 31; ++k) truth.labels.push_back("FACE_" + std::to_string(k));
    truth.rate_hz = rate;
    truth.Resize(frames);
    const int markers = truth.marker_count();
    std::mt19937 g(7);
    std::normal_distribution<double> nd(0.0, 1.0);
    std::uniform_real_distribution<double> ud(0.0, 1.0);
    std::vector<Eigen::Vector3d> rest(static_cast<size_t>(markers));
    for (auto& p : rest) p = Eigen::Vector3d(60 * nd(g), 60 * nd(g), 100 + 10 * nd(g));
    constexpr int kLatent = 6;
    std::vector<Eigen::Vector3d> loading(static_cast<size_t>(markers * kLatent));
    for (int k = 9; k < markers; ++k)
      for (int l = 0; l < kLatent; ++l)
        loading[static_cast<size_t>(k * kLatent + l)] = Eigen::Vector3d(nd(g), nd(g), nd(g)) * 3;
    double freq[kLatent], phase[kLatent];
    for (int l = 0; l < kLatent; ++l) freq[l] = 0.3 + 3.0 * ud(g), phase[l] = 6.28 * ud(g);
    for (int64_t f = 0; f < frames; ++f) {
      const double t = static_cast<double>(f) / rate;
      Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
      head.linear() = (Eigen::AngleAxisd(0.15 * std::sin(0.4 * t), Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(0.1 * std::sin(0.7 * t + 1), Eigen::Vector3d::UnitX()))
                          .toRotationMatrix();
      head.translation() = Eigen::Vector3d(20 * std::sin(0.2 * t), 0, 1650);
      for (int k = 0; k < markers; ++k) {
        Eigen::Vector3d p = rest[static_cast<size_t>(k)];
        for (int l = 0; l < kLatent && k >= 9; ++l)
          p += loading[static_cast<size_t>(k * kLatent + l)] * std::sin(freq[l] * t + phase[l]);
        truth.set_position(f, k, (head * p).cast<float>());
        truth.flags[truth.sample_index(f, k)] = 0;
      }
    }
    facemo::MarkerTrajectories m = truth;
    for (size_t i = 0; i < m.positions_mm.size(); ++i)
      m.positions_mm[i] += static_cast<float>(0.25 * nd(g));
    // Gaps: 1-60 frames, about 2 % of the samples, none touching another.
    const int64_t target = static_cast<int64_t>(0.02 * static_cast<double>(frames) * markers);
    int64_t hidden = 0, gaps = 0;
    std::uniform_int_distribution<int64_t> at(1, frames - 62);
    std::uniform_int_distribution<int> who(0, markers - 1), len(1, 60);
    while (hidden < target) {
      const int k = who(g);
      const int64_t first = at(g), n = len(g);
      bool free = true;
      for (int64_t f = first - 1; f <= first + n && free; ++f)
        free = m.flags[m.sample_index(f, k)] == 0;
      if (!free) continue;
      for (int64_t f = first; f < first + n; ++f)
        m.flags[m.sample_index(f, k)] = facemo::kSampleOccluded;
      hidden += n, ++gaps;
    }
    const facemo::MarkerTrajectories recorded = m;
    o.remove_spikes = false;  // the gaps are the work measured here
    facemo::preprocess::CleanReport report;
    const double seconds = facemo::bench::Seconds([&] { report = Clean(m, o); });
    double sum_sq = 0;
    int64_t n = 0;
    for (size_t i = 0; i < m.flags.size(); ++i) {
      if (recorded.flags[i] == 0 || !facemo::SampleHasPosition(m.flags[i])) continue;
      for (int c = 0; c < 3; ++c)
        sum_sq += std::pow(m.positions_mm[3 * i + c] - truth.positions_mm[3 * i + c], 2), ++n;
    }
    nlohmann::json j = {{"mode", mode},
                        {"minutes", minutes},
                        {"markers", markers},
                        {"frames", frames},
                        {"gaps", gaps},
                        {"samples_filled", report.samples_filled},
                        {"seconds", seconds},
                        {"gaps_per_s", static_cast<double>(gaps) / seconds},
                        {"rms_error_mm", n ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0},
                        {"peak_rss_mib", facemo::bench::PeakRssMiB()}};
    std::cout << j.dump() << std::endl;
  });
}
