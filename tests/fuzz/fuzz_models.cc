// The learned model files (coart.json, key-visemes.json, expression-space.json, rbf.json), the
// marker-vertices file and the viseme table: one input, every reader.
#include "core/visemes.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/rbf.h"
#include "synth/face_fit.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  const auto path = fuzz::InputFile(data, size, ".json");
  fuzz::ExpectErrorOrSuccess([&] { learn::CoarticulationModel::Read(path); });
  fuzz::ExpectErrorOrSuccess([&] { learn::KeyVisemes::Read(path); });
  fuzz::ExpectErrorOrSuccess([&] { learn::ExpressionSpace::Read(path); });
  fuzz::ExpectErrorOrSuccess([&] { learn::RbfModel::Read(path); });
  fuzz::ExpectErrorOrSuccess([&] { synth::ReadMarkerVertices(path); });
  fuzz::ExpectErrorOrSuccess([&] { ReadVisemeTable(path); });
  return 0;
}
