// Shared by the fuzz targets (libFuzzer, ./facemo fuzz): every reader is given the input in memory
// (its in-memory entry point parses exactly what the file reader would), and the rule every target
// follows: a facemo::Error is the expected answer to bad input; anything else escaping (another
// exception, a crash, a sanitizer report) is a finding.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "core/error.h"

namespace facemo::fuzz {

inline std::span<const uint8_t> Bytes(const uint8_t* data, size_t size) { return {data, size}; }
inline std::string_view Text(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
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
