#include "core/trc.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/memory_input.h"
#include "core/numbers.h"

namespace facemo {
namespace {

std::vector<std::string> SplitTabs(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t tab = line.find('\t', start);
    out.push_back(line.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
    if (tab == std::string::npos) break;
    start = tab + 1;
  }
  return out;
}

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \r\n");
  return s.substr(b, e - b + 1);
}

// The file's lines, counted, without a trailing CR.
class TrcLines {
 public:
  TrcLines(std::istream& in, const std::string& name) : in_(in), name_(name) {}
  // The next line; throws naming `what` at the end of the file.
  const std::string& Next(const char* what) {
    if (!TryNext()) {
      throw Error(name_ + ": line " + std::to_string(number_ + 1) + ": expected " + what +
                  ", found the end of the file");
    }
    return line_;
  }
  bool TryNext() {
    if (!std::getline(in_, line_)) return false;
    ++number_;
    if (!line_.empty() && line_.back() == '\r') line_.pop_back();
    return true;
  }
  const std::string& line() const { return line_; }
  int number() const { return number_; }

 private:
  std::istream& in_;
  const std::string& name_;
  std::string line_;
  int number_ = 0;
};

// Lines 1-3: the file type, the header keys and their values.
struct TrcHeader {
  double rate_hz = 0;
  int64_t frames = 0;
  int64_t markers = 0;
  double to_mm = 1.0;
};

TrcHeader ReadTrcHeader(TrcLines& lines, const std::string& name) {
  const std::string& first = lines.Next("the 'PathFileType' line");
  if (first.rfind("PathFileType", 0) != 0) {
    throw Error(name + ": line 1: expected 'PathFileType ...' (a TRC file), found '" +
                first.substr(0, 40) + "'");
  }
  const std::vector<std::string> keys =
      SplitTabs(lines.Next("the header keys (DataRate, NumFrames, NumMarkers, Units ...)"));
  const std::vector<std::string> values = SplitTabs(lines.Next("the header values"));
  std::map<std::string, std::string> header;
  for (size_t i = 0; i < keys.size(); ++i) {
    header[Trim(keys[i])] = i < values.size() ? Trim(values[i]) : "";
  }
  auto field = [&](const char* key) -> const std::string& {
    auto it = header.find(key);
    if (it == header.end()) {
      throw Error(name + ": line 2: expected the header key '" + key + "'");
    }
    return it->second;
  };
  TrcHeader h;
  if (!ParseNumber(field("DataRate"), h.rate_hz) || !(h.rate_hz > 0)) {
    ThrowFieldError(name, "line 3: DataRate", "a positive rate in Hz",
                    "'" + field("DataRate") + "'");
  }
  if (!ParseInteger(field("NumFrames"), h.frames) || h.frames < 0) {
    ThrowFieldError(name, "line 3: NumFrames", "a frame count", "'" + field("NumFrames") + "'");
  }
  if (!ParseInteger(field("NumMarkers"), h.markers) || h.markers < 0 || h.markers > 100000) {
    ThrowFieldError(name, "line 3: NumMarkers", "a marker count", "'" + field("NumMarkers") + "'");
  }
  const std::string units = field("Units");
  if (units == "mm")
    h.to_mm = 1.0;
  else if (units == "cm")
    h.to_mm = 10.0;
  else if (units == "m")
    h.to_mm = 1000.0;
  else
    ThrowFieldError(name, "line 3: Units", "mm, cm or m", "'" + units + "'");
  return h;
}

// Line 4's labels ("Frame#", "Time", then a label every third column); a blank one is named
// MarkerN.
std::vector<std::string> ReadTrcLabels(TrcLines& lines, int64_t markers, const std::string& name) {
  const std::string& line = lines.Next("the 'Frame# Time <labels>' line");
  const std::vector<std::string> label_fields = SplitTabs(line);
  if (label_fields.empty() || Trim(label_fields[0]) != "Frame#") {
    throw Error(name + ": line 4: expected 'Frame#', found '" + line.substr(0, 20) + "'");
  }
  std::vector<std::string> labels;
  for (int64_t k = 0; k < markers; ++k) {
    const size_t col = 2 + 3 * static_cast<size_t>(k);
    std::string label = col < label_fields.size() ? Trim(label_fields[col]) : "";
    if (label.empty()) label = "Marker" + std::to_string(k + 1);
    labels.push_back(label);
  }
  return labels;
}

// One data row's markers into frame `row` of m (a marker with an empty or non-finite coordinate
// stays a gap).
void ReadTrcRow(const std::vector<std::string>& f, int64_t row, double to_mm, int line_no,
                const std::string& name, MarkerTrajectories& m) {
  for (int k = 0; k < m.marker_count(); ++k) {
    double xyz[3];
    bool present = true;
    for (int c = 0; c < 3; ++c) {
      const size_t col = 2 + 3 * static_cast<size_t>(k) + static_cast<size_t>(c);
      if (col >= f.size() || !ParseNumber(f[col], xyz[c])) {
        if (col < f.size() && !Trim(f[col]).empty()) {
          ThrowFieldError(name,
                          "line " + std::to_string(line_no) + ": column " +
                              std::to_string(col + 1) + " (" + m.labels[static_cast<size_t>(k)] +
                              ")",
                          "a number or an empty field", "'" + f[col].substr(0, 20) + "'");
        }
        present = false;
      }
    }
    // Some writers put NaN where a marker was not seen: non-finite (or beyond float) is a gap.
    for (int c = 0; c < 3 && present; ++c)
      present = std::isfinite(static_cast<float>(xyz[c] * to_mm));
    if (!present) continue;
    const size_t s = m.sample_index(row, k);
    for (int c = 0; c < 3; ++c)
      m.positions_mm[3 * s + static_cast<size_t>(c)] = static_cast<float>(xyz[c] * to_mm);
    m.flags[s] = 0;
    m.residuals_mm[s] = 0.0f;
  }
}

// The first `rows` frames of m.
MarkerTrajectories FirstRows(const MarkerTrajectories& m, int64_t rows) {
  MarkerTrajectories cut = m;
  cut.Resize(rows);
  std::copy_n(m.positions_mm.begin(), cut.positions_mm.size(), cut.positions_mm.begin());
  std::copy_n(m.residuals_mm.begin(), cut.residuals_mm.size(), cut.residuals_mm.begin());
  std::copy_n(m.flags.begin(), cut.flags.size(), cut.flags.begin());
  return cut;
}

}  // namespace

MarkerTrajectories ReadTrc(const std::filesystem::path& path, const TrcReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::error_code ec;
  const uintmax_t file_bytes = std::filesystem::file_size(path, ec);
  return ReadTrc(in, file_bytes, path.string(), options);
}

MarkerTrajectories ReadTrcBytes(std::span<const uint8_t> bytes, const std::string& name,
                                const TrcReadOptions& options) {
  MemoryInput in(bytes);
  return ReadTrc(in, bytes.size(), name, options);
}

MarkerTrajectories ReadTrc(std::istream& in, uintmax_t file_bytes, const std::string& name,
                           const TrcReadOptions& options) {
  TrcLines lines(in, name);
  const TrcHeader h = ReadTrcHeader(lines, name);
  MarkerTrajectories m;
  m.rate_hz = h.rate_hz;
  m.labels = ReadTrcLabels(lines, h.markers, name);
  lines.Next("the 'X1 Y1 Z1 ...' line");

  // Every row holds at least "f\tt\n": bound the allocation by what the file can hold.
  const int64_t frames = h.frames;
  const int64_t max_rows = static_cast<int64_t>(file_bytes / 4) + 1;
  if (frames > max_rows) {
    ThrowFieldError(name, "line 3: NumFrames",
                    "at most " + std::to_string(max_rows) + " rows for a file of " +
                        std::to_string(file_bytes) + " bytes",
                    std::to_string(frames));
  }
  m.Resize(frames);
  int64_t row = 0;
  while (row < frames && lines.TryNext()) {
    if (Trim(lines.line()).empty()) continue;
    const std::vector<std::string> f = SplitTabs(lines.line());
    int64_t frame_number = 0;
    if (!ParseInteger(f[0], frame_number)) {
      ThrowFieldError(name, "line " + std::to_string(lines.number()) + ": Frame#",
                      "an integer frame number", "'" + f[0].substr(0, 20) + "'");
    }
    if (row == 0) m.first_frame = frame_number;
    ReadTrcRow(f, row, h.to_mm, lines.number(), name, m);
    ++row;
  }
  if (row == frames) return m;
  const std::string msg = "NumFrames is " + std::to_string(frames) + " but the file holds " +
                          std::to_string(row) + " data rows";
  if (!options.allow_truncated) throw Error(name + ": " + msg + " (file truncated?)");
  LogWarning(name + ": " + msg + "; the " + std::to_string(row) + " complete rows are kept");
  return FirstRows(m, row);
}

void WriteTrc(const std::filesystem::path& path, const MarkerTrajectories& m) {
  m.Validate(path.string());
  std::ostringstream head;
  head << "PathFileType\t4\t(X/Y/Z)\t" << path.filename().string() << "\n"
       << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
          "OrigNumFrames\n";
  char rate[32];
  const std::string buf(rate, std::to_chars(rate, rate + sizeof rate, m.rate_hz).ptr);
  head << buf << '\t' << buf << '\t' << m.frame_count << '\t' << m.marker_count() << "\tmm\t" << buf
       << '\t' << m.first_frame << '\t' << m.frame_count << "\n";
  head << "Frame#\tTime";
  for (const auto& l : m.labels) head << '\t' << l << "\t\t";
  head << "\n\t";
  for (int k = 1; k <= m.marker_count(); ++k) head << "\tX" << k << "\tY" << k << "\tZ" << k;
  head << "\n\n";
  AtomicFile out(path);
  out.Write(head.str());
  std::string row;
  for (int64_t f = 0; f < m.frame_count; ++f) {
    row.clear();
    // to_chars: locale-proof, unlike printf's %f under a non-C LC_NUMERIC.
    char num[32];
    auto r = std::to_chars(num, num + sizeof num, f + m.first_frame);
    row.append(num, r.ptr);
    row += '\t';
    r = std::to_chars(num, num + sizeof num, static_cast<double>(f) / m.rate_hz,
                      std::chars_format::fixed, 5);
    row.append(num, r.ptr);
    for (int k = 0; k < m.marker_count(); ++k) {
      const size_t s = m.sample_index(f, k);
      for (int c = 0; c < 3; ++c) {
        row += '\t';
        if (!SampleHasPosition(m.flags[s])) continue;
        r = std::to_chars(num, num + sizeof num,
                          static_cast<double>(m.positions_mm[3 * s + static_cast<size_t>(c)]),
                          std::chars_format::fixed, 5);
        row.append(num, r.ptr);
      }
    }
    row += '\n';
    out.Write(row);
  }
  out.Commit();
}

}  // namespace facemo
