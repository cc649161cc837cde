// Shared by the fuzz targets (libFuzzer, ./facemo fuzz): the input as a file for the readers that
// take a path, and the rule every target follows: a facemo::Error is the expected answer to bad
// input; anything else escaping (another exception, a crash, a sanitizer report) is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"

namespace facemo::fuzz {

// A file holding the input, named with `extension`, in /dev/shm when there is one.
inline std::filesystem::path InputFile(const uint8_t* data, size_t size,
                                       const std::string& extension) {
  static const std::filesystem::path dir =
      std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
  const auto path = dir / ("facemo-fuzz-" + std::to_string(getpid()) + extension);
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

template <typename Fn>
void ExpectErrorOrSuccess(Fn&& fn) {
  try {
    fn();
  } catch (const facemo::Error&) {
    // bad input, reported: what a reader must do
  }
}

}  // namespace facemo::fuzz
