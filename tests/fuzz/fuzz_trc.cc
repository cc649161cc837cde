#include "core/trc.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facemo::fuzz::ExpectErrorOrSuccess(
      [&] { facemo::ReadTrcBytes(facemo::fuzz::Bytes(data, size), "fuzz.trc"); });
  return 0;
}
