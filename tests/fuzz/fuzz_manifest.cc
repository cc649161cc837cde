#include "core/manifest.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = facemo::fuzz::InputFile(data, size, ".json");
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadManifest(path); });
  return 0;
}
