#include "core/wav.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facemo::fuzz::ExpectErrorOrSuccess(
      [&] { facemo::ReadAudioBytes(facemo::fuzz::Bytes(data, size), "fuzz.wav"); });
  return 0;
}
