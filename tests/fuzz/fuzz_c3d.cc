#include "core/c3d.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = facemo::fuzz::InputFile(data, size, ".c3d");
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadC3d(path); });
  return 0;
}
