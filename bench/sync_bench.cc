// facemo-sync speed on long recordings: one hour of 48 kHz audio against a copy of itself that
// starts 1.234 s later on a clock 25 ppm fast (made with libswresample), beside a simple
// baseline: one plain full-rate FFT cross-correlation (no PHAT, no coarse-to-fine).
//   facemo-bench-sync sync|baseline [--minutes M]
// One JSON line per run: seconds, samples/s, the error against the truth, peak RSS.

#include <chrono>
#include <cmath>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "fixtures/performer/media.h"
#include "preprocess/sync.h"

int main(int argc, char** argv) {
  facemo::Cli cli("bench-sync", "facemo-sync benchmark (see bench/run).");
  std::string mode;
  double minutes = 60.0;
  cli.app()
      .add_option("mode", mode, "sync or baseline")
      ->required()
      ->check(CLI::IsMember({"sync", "baseline"}));
  cli.app().add_option("--minutes", minutes, "length of the recordings")->capture_default_str();
  return cli.Run(argc, argv, [&] {
    const int fs = 48000;
    const size_t n = static_cast<size_t>(minutes * 60 * fs);
    // Speech-like: coloured noise with a pause every few seconds.
    std::vector<float> ref(n);
    std::mt19937 g(1);
    std::normal_distribution<float> nd(0.0f, 0.1f);
    float p = 0.0f;
    for (size_t i = 0; i < n; ++i) {
      p = 0.8f * p + nd(g);
      ref[i] = (i / 24000) % 5 == 3 ? 0.01f * p : p;
    }
    const double offset_s = 1.234, drift_ppm = 25.0;
    std::vector<float> shifted(ref.begin() + std::lround(offset_s * fs), ref.end());
    const int64_t in_rate = fs * 10, out_rate = std::llround(in_rate * (1 + drift_ppm * 1e-6));
    std::vector<float> other = facemo::fixtures::Resample(shifted, in_rate, out_rate);
    shifted.clear();
    shifted.shrink_to_fit();
    const double true_drift = (static_cast<double>(out_rate) / in_rate - 1) * 1e6;
    for (float& v : other) v = 0.5f * v + 0.005f * nd(g);

    const auto start = std::chrono::steady_clock::now();
    double offset = 0, drift = 0;
    if (mode == "sync") {
      const auto r = facemo::preprocess::SyncSignals(ref, other, fs);
      offset = r.offset_s;
      drift = r.drift_ppm;
    } else {
      const int len = cv::getOptimalDFTSize(static_cast<int>(ref.size() + other.size()));
      cv::Mat a = cv::Mat::zeros(1, len, CV_32F), b = cv::Mat::zeros(1, len, CV_32F);
      std::copy(ref.begin(), ref.end(), a.ptr<float>(0));
      std::copy(other.begin(), other.end(), b.ptr<float>(0));
      cv::Mat fa, fb, prod, corr;
      cv::dft(a, fa, 0, static_cast<int>(ref.size() + other.size()));
      cv::dft(b, fb);
      cv::mulSpectrums(fa, fb, prod, 0, true);
      cv::dft(prod, corr, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT);
      cv::Point best;
      cv::minMaxLoc(corr, nullptr, nullptr, nullptr, &best);
      offset = static_cast<double>(best.x < len / 2 ? best.x : best.x - len) / fs;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    nlohmann::json j = {{"mode", mode},
                        {"minutes", minutes},
                        {"seconds", seconds},
                        {"audio_seconds_per_second", minutes * 60 / seconds},
                        {"offset_error_samples", (offset - offset_s) * fs},
                        {"drift_error_ppm", mode == "sync" ? drift - true_drift : 0.0},
                        {"peak_rss_mib", facemo::bench::PeakRssMiB()}};
    std::cout << j.dump() << std::endl;
  });
}
