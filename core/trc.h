// TRC marker text files (Motion Analysis, OpenSim): a five-line tab-separated header, then one
// row per frame "Frame# Time X1 Y1 Z1 ...", an empty field for a missing coordinate.
// Layout: docs/formats/trc.md. Values are converted to mm from the header's Units (mm, cm, m).
#pragma once

#include <cstdint>
#include <filesystem>
#include <istream>
#include <span>
#include <string>

#include "core/markers.h"

namespace facemo {

struct TrcReadOptions {
  bool allow_truncated = false;  // true: fewer rows than NumFrames keeps the rows present
};

MarkerTrajectories ReadTrc(const std::filesystem::path& path, const TrcReadOptions& options = {});
// The same from bytes in memory, or from a stream of `size` bytes; `name` stands for the file.
MarkerTrajectories ReadTrcBytes(std::span<const uint8_t> bytes, const std::string& name,
                                const TrcReadOptions& options = {});
MarkerTrajectories ReadTrc(std::istream& in, uintmax_t size, const std::string& name,
                           const TrcReadOptions& options = {});

// Writes atomically, Units mm, 5 decimals (0.01 um: below float precision at 1 m).
void WriteTrc(const std::filesystem::path& path, const MarkerTrajectories& markers);

}  // namespace facemo
