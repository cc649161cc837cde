// Target faces: a GLB loaded through tinygltf and facemo's accessor reading of every morphable
// mesh (interleaved, sparse, normalized accessors are all bounds-checked).
#include "core/face_model.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facemo::fuzz::ExpectErrorOrSuccess([&] {
    const auto face = facemo::FaceModel::LoadBinary(facemo::fuzz::Bytes(data, size), "fuzz.glb");
    for (const auto& m : face.morph_meshes()) face.Geometry(m);
  });
  return 0;
}
