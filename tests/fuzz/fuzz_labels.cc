#include "core/labels.h"
#include "core/memory_input.h"
#include "core/textgrid.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  const auto bytes = fuzz::Bytes(data, size);
  fuzz::ExpectErrorOrSuccess([&] { ReadTextGridBytes(bytes, "fuzz.TextGrid"); });
  fuzz::ExpectErrorOrSuccess([&] {
    MemoryInput in(bytes);
    ReadLabelFile(in, "fuzz.lab");
  });
  fuzz::ExpectErrorOrSuccess([&] {
    MemoryInput in(bytes);
    ReadHtkLabels(in, "fuzz.lab");
  });
  fuzz::ExpectErrorOrSuccess([&] {
    MemoryInput in(bytes);
    ReadFestivalSegs(in, "fuzz.segs");
  });
  return 0;
}
