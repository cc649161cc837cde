// Target faces: a GLB loaded through tinygltf and facemo's accessor reading of every morphable
// mesh (interleaved, sparse, normalised accessors are all bounds-checked).
#include "core/face_model.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = facemo::fuzz::InputFile(data, size, ".glb");
  facemo::fuzz::ExpectErrorOrSuccess([&] {
    const auto face = facemo::FaceModel::Load(path);
    for (const auto& m : face.morph_meshes()) face.Geometry(m);
  });
  return 0;
}
