// The learned model files (coart.json, key-visemes.json, expression-space.json, rbf.json, a
// trajectory and a window model's JSON, calibration.json), the ROM pose table, the marker-vertices
// file and the viseme table: one input, every reader (a trajectory or window model that reads also
// synthesises two phones).
#include <nlohmann/json.hpp>

#include "core/json_io.h"
#include "core/visemes.h"
#include "learn/coart_file.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "learn/rbf.h"
#include "learn/rom.h"
#include "learn/trajectory.h"
#include "learn/window.h"
#include "synth/face_fit.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  const std::string name = "fuzz.json";
  // Parsed once, as each Read would (ReadJsonFile = the file's text through ParseJson).
  fuzz::ExpectErrorOrSuccess([&] {
    const nlohmann::json j = ParseJson(fuzz::Text(data, size), name);
    fuzz::ExpectErrorOrSuccess([&] { learn::KeyVisemes::FromJson(j, name); });
    fuzz::ExpectErrorOrSuccess([&] { learn::ExpressionSpace::FromJson(j, name); });
    fuzz::ExpectErrorOrSuccess([&] { learn::RbfModel::FromJson(j, name); });
    fuzz::ExpectErrorOrSuccess([&] {
      const auto m = learn::TrajectoryModel::FromJson(j, name);
      m.Synthesize({{0.0, 0.1, "AA"}, {0.1, 0.2, "P"}}, {0.0, 0.05, 0.1, 0.15});
    });
    fuzz::ExpectErrorOrSuccess([&] {
      const auto m = learn::WindowModel::FromJson(j, name);
      m.Synthesize({{0.0, 0.1, "AA"}, {0.1, 0.2, "P"}}, {0.0, 0.05, 0.1, 0.15});
    });
    fuzz::ExpectErrorOrSuccess([&] {  // its deng2006 part is CoarticulationModel::FromJson
      const auto m = learn::CoartFile::FromJson(j, name);
      if (m.kind != learn::CoartKind::kDeng2006)
        m.SynthesizeLearned({{0.0, 0.1, "AA"}, {0.1, 0.2, "P"}}, {0.0, 0.05, 0.1, 0.15});
    });
    fuzz::ExpectErrorOrSuccess([&] { synth::MarkerVerticesFromJson(j, name); });
    fuzz::ExpectErrorOrSuccess([&] {  // read, then solved onto a head's names (as synth does)
      const auto c = learn::Calibration::FromJson(j, name);
      synth::PrepareCalibratedFit(c, c.shapes, c.markers);
    });
    fuzz::ExpectErrorOrSuccess([&] { learn::RomPosesFromJson(j, name); });
  });
  fuzz::ExpectErrorOrSuccess([&] { ParseVisemeTable(std::string(fuzz::Text(data, size)), name); });
  return 0;
}
