// facemo-pairs TAKE... -o PAIRS --face FACE.glb: mocap-video reference pairs for the artist.
#include <cstdio>

#include "core/cli.h"
#include "core/take.h"
#include "preprocess/pairs.h"

int main(int argc, char** argv) {
  facemo::Cli cli(
      "pairs",
      "Choose mocap frames covering every viseme class and expression, with the synced video frame "
      "of each, "
      "and a weights table (one column per blendshape of the target face) for the artist to fill.");
  facemo::preprocess::PairsOptions o;
  std::vector<std::string> inputs;
  std::string out, face, visemes;
  auto& app = cli.app();
  app.add_option("takes", inputs,
                 "take folders or session folders (with video.mp4 and phone labels)")
      ->required();
  app.add_option("-o,--out", out, "pairs folder to create")->required();
  app.add_option("--face", face,
                 "glTF/GLB of the target face (its morph target names head the weights table)");
  app.add_option("--blendshapes", o.blendshapes, "blendshape names, instead of --face")
      ->delimiter(',');
  app.add_option("--count", o.count, "pairs to choose")->capture_default_str();
  app.add_option("--visemes", visemes, "phoneme-to-viseme table (docs/formats/visemes.md)");
  return cli.Run(argc, argv, [&] {
    if (!face.empty()) o.face = face;
    if (!visemes.empty()) o.visemes = visemes;
    std::vector<std::filesystem::path> takes;
    for (const auto& in : inputs) {
      if (std::filesystem::exists(std::filesystem::path(in) / "take.json"))
        takes.push_back(in);
      else
        for (const auto& t : facemo::ListTakeFolders(in)) takes.push_back(t);
    }
    const auto s = facemo::preprocess::MakePairs(takes, out, o, cli.progress());
    std::printf("%s\n", out.c_str());
    facemo::LogInfo(std::to_string(s.pairs) + " pairs covering " +
                    std::to_string(s.viseme_classes) + " viseme classes and " +
                    std::to_string(s.expressions) + " expressions; " +
                    std::to_string(s.blendshapes) + " blendshape columns");
  });
}
