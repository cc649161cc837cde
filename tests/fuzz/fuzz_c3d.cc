#include "core/c3d.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facemo::fuzz::ExpectErrorOrSuccess(
      [&] { facemo::ReadC3dBytes(facemo::fuzz::Bytes(data, size), "fuzz.c3d"); });
  return 0;
}
