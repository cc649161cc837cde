// TextGrid, .lab, HTK labels, Festival .segs: one input, every label reader.
#include "core/labels.h"
#include "core/textgrid.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = facemo::fuzz::InputFile(data, size, ".txt");
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadTextGrid(path); });
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadLabelFile(path); });
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadHtkLabels(path); });
  facemo::fuzz::ExpectErrorOrSuccess([&] { facemo::ReadFestivalSegs(path); });
  return 0;
}
