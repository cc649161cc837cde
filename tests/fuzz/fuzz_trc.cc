#include "core/trc.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = facemo::fuzz::InputFile(data, size, ".trc");
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadTrc(path); });
  return 0;
}
