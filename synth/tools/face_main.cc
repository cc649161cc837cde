// facemo-face: work on a head before synthesis animates it (docs/synth.md, "A new head").
// Subcommand place: a marker-vertex file from a few landmarks (synth/marker_placement.h).
// Subcommand render: frames of a synthesis as PNGs (synth/frames.h).
// Subcommand lips: where a head's lips meet, and whether a synthesis seals them (synth/lip_seal.h).
// Subcommand import: a head of OBJ meshes (a neutral, one per shape) as a glTF face (obj_head.h).
#include <cstdio>

#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"
#include "synth/frames.h"
#include "synth/lip_seal.h"
#include "synth/marker_placement.h"
#include "synth/obj_head.h"

using namespace facemo;
using namespace facemo::synth;

int main(int argc, char** argv) {
  Cli cli("face", "Prepare a head for facemo-synth.");
  auto& app = cli.app();
  app.require_subcommand(1);
  auto* place = cli.AddSubcommand(
      "place",
      "put the speaker's markers on a head from a few landmarks and write its marker-vertex "
      "file (docs/formats/marker-vertices.md)");
  PlaceMarkersOptions o;
  std::vector<std::string> landmarks;
  std::string face, visemes, out;
  place->add_option("--face", face, "the head (.glb or .gltf with morph targets)")->required();
  place
      ->add_option("--visemes", visemes,
                   "the speaker's key-visemes.json (facemo-learn visemes): the markers and their "
                   "rest shape")
      ->required();
  place
      ->add_option("--landmark", landmarks,
                   "LABEL=VERTEX or LABEL=X,Y,Z (the mesh's coordinates), repeated, at least 4: "
                   "e.g. NOSE_TIP=1150 EYE_OUT_L=1766 EYE_OUT_R=1767 LCL=590 LCR=589 CHIN=216")
      ->required();
  place->add_option("--mesh", o.mesh,
                    "the mesh to mark (default: the morph mesh with the most "
                    "vertices)");
  place
      ->add_option("--targets", o.targets,
                   "the targets synthesis fits, space or comma separated (default: with an "
                   "ARKit set, every target but the viseme_* ones; else all)")
      ->delimiter(',');
  place
      ->add_option("--max-landmark-offset", o.max_landmark_offset_mm,
                   "how far a position landmark may be off the surface, mm of the speaker")
      ->capture_default_str();
  place->add_option("-o,--out", out, "the marker-vertex file to write")->required();
  place->add_flag("--strict", o.strict,
                  "refuse (write nothing) when a landmark lies off the skin the others are on");
  auto* render = cli.AddSubcommand(
      "render", "draw a synthesis's face at chosen moments as PNGs (the preview's renderer)");
  RenderFramesOptions r;
  std::string render_out;
  render->add_option("--face", r.face, "the head to draw (a synthesis's face.glb)")->required();
  render->add_option("--weights", r.weights, "the synthesis's weights.csv")->required();
  render->add_option("--phones", r.phones,
                     "its phones.TextGrid or label file (closures are then taken on p, b, m)");
  render
      ->add_option("--at", r.at,
                   "closure, open, smile or seconds, repeated; each makes NAME.png "
                   "(t1.250.png)")
      ->capture_default_str();
  render->add_option("--renderer", r.renderer, "gl (OpenGL ES) or sketch (flat, painter's order)")
      ->check(CLI::IsMember({"gl", "sketch"}))
      ->capture_default_str();
  render->add_option("--size", r.size_px, "pixels a side")->capture_default_str();
  render->add_option("-o,--out", render_out, "the folder for the PNGs")->required();
  auto* lips = cli.AddSubcommand(
      "lips",
      "find where a head's upper and lower lip meet and, given a synthesis's weights and phones, "
      "whether each P, B and M seals them");
  InspectLipsOptions l;
  lips->add_option("--face", l.face, "the head (.glb or .gltf)")->required();
  lips->add_option("--mesh", l.mesh, "the mesh (default: the morph mesh with the most vertices)");
  lips->add_option("--weights", l.weights, "a synthesis's weights.csv");
  lips->add_option("--phones", l.phones, "its phones.TextGrid or label file");
  auto* import = cli.AddSubcommand(
      "import", "make a glTF face from OBJ meshes: a neutral and one per shape at full activation");
  ImportObjOptions im;
  std::string im_out;
  import->add_option("--neutral", im.neutral, "the rest shape's OBJ")->required();
  import
      ->add_option("--shapes", im.shapes,
                   "shape OBJs, or folders of them (each file a morph target named by its stem)")
      ->required();
  import->add_option("--scale", im.scale, "OBJ units per metre (1: metres, 100: cm, 1000: mm)")
      ->capture_default_str();
  import->add_option("-o,--out", im_out, "the .glb to write")->required();
  return cli.Run(argc, argv, [&] {
    if (import->parsed()) {
      im.out = im_out;
      const ImportObjSummary s = RunImportObj(im);
      std::printf("%s\n", im_out.c_str());
      LogInfo(s.Describe());
      return;
    }
    if (lips->parsed()) {
      const InspectLipsSummary s = RunInspectLips(l);
      std::printf("%s", s.Table().c_str());
      LogInfo(s.Describe());
      return;
    }
    if (render->parsed()) {
      r.out = render_out;
      const RenderFramesSummary s = RunRenderFrames(r);
      for (const auto& f : s.frames)
        std::printf("%s\t%s s\n", f.png.string().c_str(), FormatFixed(f.time_s, 3).c_str());
      LogInfo(std::to_string(s.frames.size()) + " frames drawn by " + s.renderer + ", " +
              FormatFixed(s.render_ms, 1) + " ms each");
      return;
    }
    o.face = face;
    o.visemes = visemes;
    o.out = out;
    for (const auto& text : landmarks) {
      auto [label, where] = ParseLandmark(text);
      if (!o.landmarks.emplace(label, where).second)
        throw UsageError("--landmark " + label + " is given twice");
    }
    const PlaceMarkersSummary s = RunPlaceMarkers(o);
    std::printf("%s\n", out.c_str());
    LogInfo(s.Table());
    for (const auto& w : s.Warnings()) LogWarning(w);
  });
}
