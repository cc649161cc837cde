// Mocap-video reference pairs (paper Sec. VI-C; facemo-pairs; docs/formats/pairs.md): a small set
// of mocap frames that covers the viseme and expression space, each with the video frame showing
// the same instant (through sync.json), for an artist to match with blendshape weights of a
// target face. The RBF mapping of the learn stage is fitted on these pairs.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/visemes.h"

namespace facemo::preprocess {

struct PairsOptions {
  int count = 40;    // pairs to choose (at least one per viseme class and expression present)
  int pca_dims = 8;  // dimensions of the PCA space the frames are spread in
  std::optional<std::filesystem::path>
      face;                              // glTF/GLB whose morph target names head the weights table
  std::vector<std::string> blendshapes;  // or the names given directly
  std::optional<std::filesystem::path> visemes;  // phoneme-to-viseme table (default: core's)
  std::vector<std::string> exclude_markers = {"LID_UP_L", "LID_LOW_L", "LID_UP_R",
                                              "LID_LOW_R"};  // eyelids
  void Check() const;
};

struct PairsSummary {
  int pairs = 0;
  int viseme_classes = 0;
  int expressions = 0;
  int blendshapes = 0;
};

// The morph target names of a glTF/GLB (mesh.extras.targetNames of the meshes that have morph
// targets; they must agree). Throws facemo::Error naming the file.
std::vector<std::string> ReadBlendshapeNames(const std::filesystem::path& gltf);

// takes: take folders with video.mp4 and phone labels (the take's "phones" file, else
// truth/phones.lab). Each take's video is synced to its take.wav (facemo-sync's method). Writes
// `out` (which must not exist yet).
PairsSummary MakePairs(const std::vector<std::filesystem::path>& takes,
                       const std::filesystem::path& out, const PairsOptions& options,
                       Progress& progress = Progress::Silent());

}  // namespace facemo::preprocess
