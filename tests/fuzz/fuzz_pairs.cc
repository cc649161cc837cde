// A mocap-video pairs folder as facemo-learn rbf reads it: pairs.json and the artist's
// weights.csv. The input holds both, split at its first NUL byte (pairs.json before, weights.csv
// after; no NUL: weights.csv is missing), the seeds are made so by ./facemo fuzz.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "learn/rbf.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  static const std::filesystem::path folder = [] {
    const std::filesystem::path base =
        std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    auto f = base / ("facemo-fuzz-pairs-" + std::to_string(getpid()));
    std::filesystem::create_directories(f);
    return f;
  }();
  const uint8_t* split = std::find(data, data + size, uint8_t{0});
  std::ofstream(folder / "pairs.json", std::ios::binary)
      .write(reinterpret_cast<const char*>(data), split - data);
  std::filesystem::remove(folder / "weights.csv");
  if (split != data + size) {
    std::ofstream(folder / "weights.csv", std::ios::binary)
        .write(reinterpret_cast<const char*>(split + 1), data + size - split - 1);
  }
  fuzz::ExpectErrorOrSuccess([&] { learn::ReadPairs(folder); });
  return 0;
}
