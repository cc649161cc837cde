// C3D read throughput and peak memory against a plain whole-file fread of the same file.
//
//   facemo-bench-c3d generate FILE [--markers N] [--frames N]   write an Intel float C3D
//   facemo-bench-c3d fread FILE                                  baseline: one fread into RAM
//   facemo-bench-c3d read FILE                                   facemo::ReadC3d
// Each mode prints one JSON line: seconds, MB/s and the process's peak RSS. bench/run drives it,
// one process per measurement so that peak memory belongs to that measurement alone.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "core/c3d.h"
#include "core/cli.h"
#include "core/error.h"

namespace {

void Generate(const std::string& path, int markers, int64_t frames) {
  facemo::C3dFile f;
  for (int m = 0; m < markers; ++m) f.points.labels.push_back("M" + std::to_string(m));
  f.points.rate_hz = 120.0;
  f.points.Resize(frames);
  for (int64_t t = 0; t < frames; ++t) {
    for (int m = 0; m < markers; ++m) {
      const size_t s = f.points.sample_index(t, m);
      if ((t * 7 + m) % 101 == 0) continue;  // ~1 % gaps, as on a real face
      float* p = &f.points.positions_mm[3 * s];
      p[0] = static_cast<float>(m) + 0.001f * static_cast<float>(t % 1000);
      p[1] = 100.0f - 0.002f * static_cast<float>(t % 500);
      p[2] = 1500.0f + 0.01f * static_cast<float>(m);
      f.points.flags[s] = 0;
      f.points.residuals_mm[s] = 0.3f;
      f.points.camera_masks[s] = 0x3f;
    }
  }
  f.point_scale = -0.01;
  facemo::WriteC3d(path, f);
}

}  // namespace

int main(int argc, char** argv) {
  facemo::Cli cli("bench-c3d", "C3D read benchmark (see bench/run).");
  std::string mode, path;
  int markers = 200;
  int64_t frames = 100000;
  cli.app()
      .add_option("mode", mode, "generate, fread or read")
      ->required()
      ->check(CLI::IsMember({"generate", "fread", "read"}));
  cli.app().add_option("file", path, "the C3D file")->required();
  cli.app().add_option("--markers", markers, "markers to generate")->capture_default_str();
  cli.app().add_option("--frames", frames, "frames to generate")->capture_default_str();
  return cli.Run(argc, argv, [&] {
    const auto start = std::chrono::steady_clock::now();
    uint64_t checksum = 0;
    if (mode == "generate") {
      Generate(path, markers, frames);
    } else if (mode == "fread") {
      const uintmax_t size = std::filesystem::file_size(path);
      std::vector<unsigned char> buf(size);
      std::FILE* f = std::fopen(path.c_str(), "rb");
      if (!f) throw facemo::Error(path + ": cannot open");
      const size_t got = std::fread(buf.data(), 1, buf.size(), f);
      std::fclose(f);
      if (got != size) throw facemo::Error(path + ": short read");
      for (size_t i = 0; i < size; i += 4096) checksum += buf[i];
    } else {
      const facemo::C3dFile c = facemo::ReadC3d(path);
      for (size_t i = 0; i < c.points.positions_mm.size(); i += 1024)
        checksum += static_cast<uint64_t>(c.points.positions_mm[i]);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
    nlohmann::json j = {{"mode", mode},
                        {"file_mb", mb},
                        {"seconds", seconds},
                        {"mb_per_s", mb / seconds},
                        {"peak_rss_mib", facemo::bench::PeakRssMiB()},
                        {"checksum", checksum}};
    std::cout << j.dump() << std::endl;
  });
}
