// The preview's renderer: facemo-bench-render FACE... draws each face for FRAMES frames (default
// 150, five seconds at 30 fps) at 480 x 480 with moving weights (every target on its own slow sine,
// so every frame re-morphs and re-lights the face), by OpenGL ES (synth/render_gl.h) and by the
// sketch renderer facemo drew with before (the baseline), and prints one JSON line per face:
// setup seconds, milliseconds a frame, frames a second, the renderer's description and the
// process's peak memory. Drawing only: encoding the video is the same for both.

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "core/face_model.h"
#include "synth/preview.h"

int main(int argc, char** argv) {
  using namespace facemo;
  facemo::Cli cli("bench-render",
                  "Preview renderer benchmark (see bench/run): OpenGL ES against the sketch on "
                  "given faces; one JSON line per face on stdout.");
  std::vector<std::string> faces;
  int frames = 150, size = 480;
  cli.app().add_option("faces", faces, "faces (.glb)")->required();
  cli.app().add_option("--frames", frames, "frames to draw")->capture_default_str();
  cli.app().add_option("--size", size, "pixels a side")->capture_default_str();
  return cli.Run(argc, argv, [&] {
    for (const auto& path : faces) {
      const FaceModel face = FaceModel::Load(path);
      const auto& names = face.target_names();
      const auto n = static_cast<Eigen::Index>(names.size());
      nlohmann::json line = {{"face", path}, {"targets", n}, {"frames", frames}, {"size", size}};
      size_t triangles = 0;
      for (const auto& p : face.Scene().primitives) triangles += p.triangles.size();
      line["triangles"] = triangles;
      for (const std::string renderer : {"gl", "sketch"}) {
        std::unique_ptr<synth::PreviewRenderer> r;
        const double setup = bench::Seconds(
            [&] { r = std::make_unique<synth::PreviewRenderer>(face, names, size, renderer); });
        std::vector<unsigned char> bgr(static_cast<size_t>(size) * size * 3);
        const double draw = bench::Seconds([&] {
          for (int f = 0; f < frames; ++f) {
            Eigen::VectorXd w(n);
            for (Eigen::Index k = 0; k < n; ++k)
              w(k) = 0.25 + 0.25 * std::sin(0.11 * f + 0.7 * static_cast<double>(k));
            r->Render(w, bgr.data());
          }
        });
        line[renderer] = {{"description", r->description()},
                          {"setup_s", setup},
                          {"ms_per_frame", 1000.0 * draw / frames},
                          {"frames_per_s", frames / draw}};
      }
      line["peak_rss_mib"] = bench::PeakRssMiB();
      std::printf("%s\n", line.dump().c_str());
    }
  });
}
