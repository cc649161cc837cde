// A mocap-video pairs folder as facemo-learn rbf reads it: pairs.json and the artist's
// weights.csv. The input holds both, split at its first NUL byte (pairs.json before, weights.csv
// after; no NUL: an empty weights.csv), read in memory; the seeds are made so by ./facemo fuzz.
#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/json_io.h"
#include "core/memory_input.h"
#include "learn/rbf.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  const std::filesystem::path folder = "fuzz-pairs";
  const uint8_t* split = std::find(data, data + size, uint8_t{0});
  const uint8_t* csv = split == data + size ? split : split + 1;
  fuzz::ExpectErrorOrSuccess([&] {
    const nlohmann::json j = ParseJson(fuzz::Text(data, static_cast<size_t>(split - data)),
                                       (folder / "pairs.json").string());
    MemoryInput weights(fuzz::Bytes(csv, static_cast<size_t>(data + size - csv)));
    learn::ReadPairs(j, weights, folder);
  });
  return 0;
}
