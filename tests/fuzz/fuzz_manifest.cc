#include "core/manifest.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facemo::fuzz::ExpectErrorOrSuccess(
      [&] { facemo::ParseManifest(facemo::fuzz::Text(data, size), "fuzz/take.json"); });
  return 0;
}
