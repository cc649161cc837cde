// facemo-retarget: a captured take onto a head (docs/synth.md, "A captured take onto a head"):
// the head's weights (weights.csv), the animated head (face.glb), viewer.html with the take's
// sound, a preview video, a plot and a report. Parses flags into synth::RetargetOptions
// (synth/retarget.h) and prints what RunRetarget made.
#include <cstdio>

#include "core/cli.h"
#include "core/numbers.h"
#include "synth/retarget.h"

using namespace facemo;

int main(int argc, char** argv) {
  Cli cli("retarget",
          "Put a captured take onto a head: the head's blendshape weights solved from the take's "
          "markers (with the speaker's ROM calibration, or the head's marked vertices), an "
          "animated glTF head, a viewer page with the take's sound and a preview video.");
  synth::RetargetOptions o;
  std::string take, out;
  bool no_preview = false, no_viewer = false;
  auto& app = cli.app();
  app.add_option("take", take, "a normalized take folder (facemo-normalize)")->required();
  app.add_option("--face", o.face, "the head (.glb/.gltf with morph targets)")->required();
  app.add_option("--calibration", o.calibration,
                 "calibration.json (facemo-learn rom): the speaker's own shapes, any ARKit head");
  app.add_option("--marker-vertices", o.marker_vertices,
                 "the head's vertex under each marker (docs/formats/marker-vertices.md), without a "
                 "calibration; the default: the head's own");
  app.add_option("--rest-frame", o.rest_frame,
                 "without a calibration: the frame at rest (default: the median of the first "
                 "0.25 s)");
  app.add_option("--gltf-rate", o.gltf_rate, "animation keys per second in face.glb")
      ->capture_default_str();
  app.add_flag("--no-preview", no_preview, "skip the preview video");
  app.add_option("--renderer", o.renderer, "what draws the preview: gl (OpenGL ES) or sketch")
      ->check(CLI::IsMember({"gl", "sketch"}))
      ->capture_default_str();
  app.add_flag("--no-viewer", no_viewer, "skip viewer.html");
  app.add_flag("--strict", o.strict, "exit 1 on any quality warning (the output is kept)");
  bool no_lip_seal = false;
  app.add_flag("--no-lip-seal", no_lip_seal,
               "do not hold the head's lips together at P, B and M (they are still counted)");
  app.add_option("-o,--out", out, "output folder to create")->required();
  return cli.Run(argc, argv, [&] {
    o.take = take, o.out = out, o.preview = !no_preview, o.viewer = !no_viewer;
    o.seal_lips = !no_lip_seal;
    const synth::RetargetSummary s = synth::RunRetarget(o, cli.progress());
    std::printf("%s\n", out.c_str());
    LogInfo(std::to_string(s.frames) + " frames at " + FormatFixed(s.rate_hz, 1) + " Hz onto " +
            std::to_string(s.animated_targets) + " targets; " + std::to_string(s.warnings.size()) +
            " quality warnings");
  });
}
