#include "core/labels.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/numbers.h"

namespace facemo {

namespace {
std::ifstream Open(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  return in;
}
}  // namespace

std::vector<TimedLabel> ReadLabelFile(const std::filesystem::path& path) {
  std::ifstream in = Open(path);
  return ReadLabelFile(in, path.string());
}

std::vector<TimedLabel> ReadLabelFile(std::istream& in, const std::string& name) {
  std::vector<TimedLabel> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string s; words >> s;) w.push_back(s);
    if (w.empty()) continue;
    TimedLabel l;
    const std::string where = "line " + std::to_string(line_no);
    if (w.size() < 3 || !ParseNumber(w[0], l.start_s) || !ParseNumber(w[1], l.end_s) ||
        !std::isfinite(l.start_s) || !std::isfinite(l.end_s)) {
      ThrowFieldError(name, where, "'start end label' in seconds", "'" + line.substr(0, 40) + "'");
    }
    if (l.end_s < l.start_s) ThrowFieldError(name, where, "end >= start", line.substr(0, 40));
    l.label = w[2];
    for (size_t i = 3; i < w.size(); ++i) l.label += " " + w[i];
    out.push_back(l);
  }
  return out;
}

std::string FormatLabelFile(const std::vector<TimedLabel>& labels) {
  std::string s;
  for (const auto& l : labels)
    s += FormatFixed(l.start_s, 6) + ' ' + FormatFixed(l.end_s, 6) + ' ' + l.label + '\n';
  return s;
}

std::vector<TimedLabel> ReadHtkLabels(const std::filesystem::path& path) {
  std::ifstream in = Open(path);
  return ReadHtkLabels(in, path.string());
}

std::vector<TimedLabel> ReadHtkLabels(std::istream& in, const std::string& name) {
  std::vector<TimedLabel> labels = ReadLabelFile(in, name);
  for (auto& l : labels) {
    l.start_s *= 1e-7;
    l.end_s *= 1e-7;
  }
  return labels;
}

std::string FormatHtkLabels(const std::vector<TimedLabel>& labels) {
  std::string s;
  for (const auto& l : labels) {
    s += std::to_string(std::llround(l.start_s * 1e7)) + ' ' +
         std::to_string(std::llround(l.end_s * 1e7)) + ' ' + l.label + '\n';
  }
  return s;
}

std::vector<TimedLabel> ReadFestivalSegs(const std::filesystem::path& path) {
  std::ifstream in = Open(path);
  return ReadFestivalSegs(in, path.string());
}

std::vector<TimedLabel> ReadFestivalSegs(std::istream& in, const std::string& name) {
  std::vector<TimedLabel> out;
  std::string line;
  int line_no = 0;
  bool body = false;
  double previous_end = 0.0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!body) {
      body = line.rfind('#', 0) == 0;  // the header ends at the "#" line
      continue;
    }
    std::istringstream w(line);
    std::string end, colour, label;
    if (!(w >> end)) continue;
    TimedLabel l;
    if (!(w >> colour >> label) || !ParseNumber(end, l.end_s) || !std::isfinite(l.end_s)) {
      ThrowFieldError(name, "line " + std::to_string(line_no), "'end_time colour label'",
                      "'" + line.substr(0, 40) + "'");
    }
    if (l.end_s < previous_end)
      ThrowFieldError(name, "line " + std::to_string(line_no), "increasing end times", end);
    l.start_s = previous_end;
    l.label = label;
    previous_end = l.end_s;
    out.push_back(l);
  }
  if (!body) throw Error(name + ": expected Festival's '#' line before the segments");
  return out;
}

}  // namespace facemo
