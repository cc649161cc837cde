// Timed labels (phones, words) as "start end label" lines in seconds, whitespace-separated: the
// `phones.lab` / `words.lab` of a take folder, HTK-style .lab files in seconds, the Haskins set.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace facemo {

struct TimedLabel {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string label;  // may contain spaces (the rest of the line)
};

// Throws facemo::Error naming the file and the line for anything but "start end label".
std::vector<TimedLabel> ReadLabelFile(const std::filesystem::path& path);
std::string FormatLabelFile(const std::vector<TimedLabel>& labels);  // 6 decimals

}  // namespace facemo
