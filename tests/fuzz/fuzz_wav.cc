#include "core/wav.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = facemo::fuzz::InputFile(data, size, ".wav");
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadAudio(path); });
  return 0;
}
