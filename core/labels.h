// Timed labels (phones, words) as "start end label" lines in seconds, whitespace-separated: the
// `phones.lab` / `words.lab` of a take folder, HTK-style .lab files in seconds, the Haskins set.
#pragma once

#include <filesystem>
#include <istream>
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
// Each reader also reads a stream (a file's bytes in memory: MemoryInput), `name` standing for it.
std::vector<TimedLabel> ReadLabelFile(std::istream& in, const std::string& name);
std::string FormatLabelFile(const std::vector<TimedLabel>& labels);  // 6 decimals

// HTK/ESPS label files: "start end label" with times in units of 100 ns (HTK's convention).
std::vector<TimedLabel> ReadHtkLabels(const std::filesystem::path& path);
std::vector<TimedLabel> ReadHtkLabels(std::istream& in, const std::string& name);
std::string FormatHtkLabels(const std::vector<TimedLabel>& labels);

// Festival's .segs (utt.save.segs): a "#" line, then "end_time colour label" per segment; each
// segment starts where the previous one ended (the first at 0).
std::vector<TimedLabel> ReadFestivalSegs(const std::filesystem::path& path);
std::vector<TimedLabel> ReadFestivalSegs(std::istream& in, const std::string& name);

}  // namespace facemo
