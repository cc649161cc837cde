// Praat TextGrid files (docs/formats/textgrid.md): interval tiers ("words", "phones") and point
// tiers, read in both of Praat's text layouts (long "text file" and "short text file"; UTF-8 or
// UTF-16 with a byte-order mark), written in the long layout.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/labels.h"

namespace facemo {

struct TextGridTier {
  std::string name;
  bool interval = true;  // IntervalTier; false: TextTier (points: start_s == end_s)
  double xmin_s = 0.0, xmax_s = 0.0;
  std::vector<TimedLabel> items;
};

struct TextGrid {
  double xmin_s = 0.0, xmax_s = 0.0;
  std::vector<TextGridTier> tiers;
  const TextGridTier* Find(const std::string& name) const;  // nullptr if absent
};

// Throws facemo::Error naming the file and what was expected where.
TextGrid ReadTextGrid(const std::filesystem::path& path);
// The same from bytes in memory, or from the text itself; `name` stands for the file in messages.
TextGrid ReadTextGridBytes(std::span<const uint8_t> bytes, const std::string& name);
TextGrid ParseTextGrid(const std::string& text, const std::string& name);
void WriteTextGrid(const std::filesystem::path& path, const TextGrid& grid);  // atomic, UTF-8

}  // namespace facemo
