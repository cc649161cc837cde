// facemo-synth: expressive facial animation from phones with times, text and speech, or text
// alone, and the learned models (Algorithm 2): markers (synth.c3d), the face's blendshape
// weights (weights.csv), the animated face (face.glb), a preview video, a report and plots.
// Parses flags into synth::SynthOptions (synth/stage.h) and prints what RunSynth made.
#include <cstdio>
#include <cstdlib>

#include "core/cli.h"
#include "core/phonesets.h"
#include "synth/stage.h"

using namespace facemo;

namespace {

std::string DefaultFacePath() {
  if (const char* env = std::getenv("FACEMO_DEFAULT_FACE")) return env;
  return FACEMO_DEFAULT_FACE;
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli("synth",
          "Synthesise expressive facial animation from phones with times, text and speech, or "
          "text alone, with the learned models: markers, blendshape weights, an animated glTF "
          "face and a preview video.");
  synth::SynthOptions o;
  o.face = DefaultFacePath();
  std::string out;
  bool no_preview = false, no_viewer = false;
  auto& app = cli.app();
  app.add_option("--phones", o.phones, "phones with times: TextGrid, or 'start end label' lines");
  app.add_option("--text", o.text,
                 "the sentence: aligned to --audio on the fly (facemo-align), or timed by the "
                 "learned phone durations without it")
      ->check(facemo::NonBlankText());
  app.add_option("--audio", o.audio,
                 "the speech (any format FFmpeg reads for --text; WAV for the preview's sound)");
  app.add_option("--corrections", o.corrections, "with --text and --audio: facemo-align's table")
      ->capture_default_str();
  app.add_option("--tier", o.tier, "TextGrid tier")->capture_default_str();
  app.add_option("--phoneset", o.phoneset, "phone set of the labels")
      ->check(CLI::IsMember(facemo::PhoneSetNames()))
      ->capture_default_str();
  app.add_option("--coart", o.coart, "coart.json (facemo-learn coart)")->required();
  app.add_option("--coart-model", o.coart_model,
                 "co-articulation model: file (the one coart.json chose), deng2006 (the paper's), "
                 "trajectory, window or fusion (when the file holds it)")
      ->check(CLI::IsMember({"file", "deng2006", "trajectory", "window", "fusion"}))
      ->capture_default_str();
  app.add_option("--visemes", o.visemes, "key-visemes.json (facemo-learn visemes)")->required();
  app.add_option("--expression-space", o.expression_space,
                 "expression-space.json (facemo-learn expr)");
  app.add_option("--expression", o.expression, "expression name (needs --expression-space)");
  app.add_option("--intensity", o.intensity, "0..1, or a file of 'time value' lines")
      ->capture_default_str();
  app.add_option("--rate", o.rate, "marker frames per second")->capture_default_str();
  app.add_option("--seed", o.patch.seed, "random seed of the patch sampling")
      ->capture_default_str();
  app.add_option("--patch", o.patch.patch, "patch size, samples")->capture_default_str();
  app.add_option("--boundary", o.patch.boundary, "boundary zone, samples")->capture_default_str();
  app.add_option("--tolerance", o.patch.tolerance, "patch tolerance (relative)")
      ->capture_default_str();
  app.add_option("--face", o.face,
                 "target face (.glb/.gltf with morph targets; default: the bundled face, "
                 "fixtures/face/default-face.glb)");
  app.add_option("--rbf", o.rbf,
                 "rbf.json (facemo-learn rbf, from the artist's weights table): the face's weights "
                 "through it instead of the morph-target fit");
  app.add_option("--marker-vertices", o.marker_vertices,
                 "the mesh vertex under each marker (docs/formats/marker-vertices.md); the default "
                 "face carries its own");
  app.add_option("--calibration", o.calibration,
                 "calibration.json (facemo-learn rom, the speaker's range of motion): the markers "
                 "explained by the speaker's own shapes, any ARKit head, no marked vertices");
  app.add_option("--gltf-rate", o.gltf_rate, "animation keys per second in face.glb")
      ->capture_default_str();
  app.add_flag("--no-preview", no_preview, "skip the preview video");
  app.add_option("--renderer", o.renderer, "what draws the preview: gl (OpenGL ES) or sketch")
      ->check(CLI::IsMember({"gl", "sketch"}))
      ->capture_default_str();
  app.add_flag("--no-viewer", no_viewer, "skip viewer.html (the page that plays the animation)");
  bool no_lip_seal = false;
  app.add_flag("--no-lip-seal", no_lip_seal,
               "do not hold the head's lips together at P, B and M (they are still counted)");
  app.add_flag("--strict", o.strict,
               "exit 1 when the result looks broken (quality warnings, docs/synth.md); the output "
               "is still written");
  app.add_option("-o,--out", out, "output folder to create")->required();

  return cli.Run(argc, argv, [&] {
    o.out = out;
    o.preview = !no_preview;
    o.viewer = !no_viewer;
    o.seal_lips = !no_lip_seal;
    const synth::SynthSummary s = synth::RunSynth(o, cli.progress());
    std::printf("%s\n", out.c_str());
    std::string speech =
        std::to_string(s.frames) + " frames; " + learn::CoartKindName(s.kind) + " co-articulation";
    if (s.learned_markers) speech += " (" + std::to_string(s.learned_markers) + " markers)";
    LogInfo(speech + "; deng2006 joins: " + std::to_string(s.speech.triphones) + " triphones, " +
            std::to_string(s.speech.diphones) + " diphones, " + std::to_string(s.speech.cosine) +
            " cosine; " + std::to_string(s.animated_targets) + " face targets animated" +
            (s.warnings.empty()
                 ? std::string()
                 : "; quality warnings: " + std::to_string(s.warnings.size()) + " (report.md)"));
  });
}
