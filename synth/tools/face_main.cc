// facemo-face: work on a head before synthesis animates it (docs/synth.md, "A new head").
// Subcommand place: a marker-vertex file from a few landmarks (synth/marker_placement.h).
#include <cstdio>

#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"
#include "synth/marker_placement.h"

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
  return cli.Run(argc, argv, [&] {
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
    std::string table = "marker        vertex  to surface  to vertex\n";
    double worst = 0;
    for (const auto& m : s.markers) {
      std::string label = m.label;
      label.resize(std::max<size_t>(label.size(), 12), ' ');
      std::string note = m.landmark ? "  landmark" : "";
      if (!m.mirror_of.empty()) note += "  mirrors " + m.mirror_of;
      if (m.rides_jaw) note += "  rides the jaw";
      table += label + "  " + std::to_string(m.vertex) + "  " + FormatFixed(m.surface_mm, 1) +
               " mm  " + FormatFixed(m.vertex_mm, 1) + " mm" + note + "\n";
      worst = std::max(worst, m.surface_mm);
    }
    LogInfo(table + std::to_string(s.markers.size()) + " markers on mesh " + s.mesh +
            ": landmarks fit by the similarity to " + FormatFixed(s.similarity_rms_mm, 1) +
            " mm RMS, the farthest marker " + FormatFixed(worst, 1) + " mm from the surface");
  });
}
