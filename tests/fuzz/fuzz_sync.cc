// The preprocess stage's small files: sync.json (facemo-sync), the boundary-corrections table and a
// CMU-style pronunciation dictionary (looked up word by word, as the aligner does): one input,
// every reader.
#include "core/json_io.h"
#include "core/memory_input.h"
#include "preprocess/boundary_corrections.h"
#include "preprocess/lexicon.h"
#include "preprocess/sync.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  const std::filesystem::path path = "fuzz.json";
  const auto bytes = fuzz::Bytes(data, size);
  fuzz::ExpectErrorOrSuccess(
      [&] { preprocess::SyncFromJson(ParseJson(fuzz::Text(data, size), path), path.string()); });
  fuzz::ExpectErrorOrSuccess([&] {
    MemoryInput in(bytes);
    const auto table = preprocess::BoundaryCorrections::Read(in, path);
    table.Offset("AA", "L");
    table.Offset("sil", "CH");
  });
  fuzz::ExpectErrorOrSuccess([&] {
    const auto lexicon = preprocess::Lexicon::Parse(std::string(fuzz::Text(data, size)), path);
    for (const char* word : {"the", "birch", "a", "zebra", "canoe(2)"}) lexicon.Find(word);
  });
  return 0;
}
