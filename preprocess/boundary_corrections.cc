#include "preprocess/boundary_corrections.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/numbers.h"
#include "core/phonesets.h"

#ifndef FACEMO_SOURCE_DIR
#error "FACEMO_SOURCE_DIR must name the source tree (set by preprocess/CMakeLists.txt)"
#endif

namespace facemo::preprocess {
namespace {

constexpr const char* kMagic = "# facemo-boundary-corrections 1";
constexpr const char* kLevels[] = {"class", "phone-class", "class-phone"};

std::string Key(int level, const std::string& left, const std::string& right) {
  switch (level) {
    case 0:
      return std::string(ArpabetClass(left)) + " " + ArpabetClass(right);
    case 1:
      return left + " " + ArpabetClass(right);
    default:
      return std::string(ArpabetClass(left)) + " " + right;
  }
}

}  // namespace

std::filesystem::path BoundaryCorrections::FestivalTablePath() {
  return std::filesystem::path(FACEMO_SOURCE_DIR) / "preprocess/data/festival-kal-diphone.tsv";
}

BoundaryCorrections BoundaryCorrections::Train(const std::vector<BoundaryError>& boundaries,
                                               double k) {
  BoundaryCorrections c;
  c.trained_ = boundaries.size();
  if (boundaries.empty()) return c;
  double sum = 0;
  for (const auto& b : boundaries) sum += b.error_s;
  c.global_s_ = sum / boundaries.size();
  // Class pairs, shrunk towards the global offset.
  std::map<std::string, std::pair<double, int>> acc;
  for (const auto& b : boundaries) {
    auto& a = acc[Key(0, b.left, b.right)];
    a.first += b.error_s;
    a.second += 1;
  }
  for (const auto& [key, a] : acc) {
    c.tables_["class"][key] = {(a.first + k * c.global_s_) / (a.second + k), a.second};
  }
  // Residuals against the class-pair estimate, shrunk towards zero.
  for (int level = 1; level <= 2; ++level) {
    std::map<std::string, std::pair<double, int>> res;
    for (const auto& b : boundaries) {
      auto& a = res[Key(level, b.left, b.right)];
      a.first += b.error_s - c.tables_["class"][Key(0, b.left, b.right)].offset_s;
      a.second += 1;
    }
    for (const auto& [key, a] : res) {
      c.tables_[kLevels[level]][key] = {a.first / (a.second + k), a.second};
    }
  }
  return c;
}

double BoundaryCorrections::Offset(const std::string& left, const std::string& right) const {
  double offset = global_s_;
  auto find = [&](int level) -> const Cell* {
    auto t = tables_.find(kLevels[level]);
    if (t == tables_.end()) return nullptr;
    auto it = t->second.find(Key(level, left, right));
    return it == t->second.end() ? nullptr : &it->second;
  };
  if (const Cell* c = find(0)) offset = c->offset_s;
  for (int level = 1; level <= 2; ++level) {
    if (const Cell* c = find(level)) offset += c->offset_s;
  }
  return offset;
}

void BoundaryCorrections::Write(const std::filesystem::path& path,
                                const std::string& provenance) const {
  std::ostringstream out;
  out << kMagic << "\n";
  out << "# " << provenance << "\n";
  out << "# level\tleft\tright\toffset_ms\tcount\n";
  out << "global\t*\t*\t" << FormatFixed(global_s_ * 1000, 3) << "\t" << trained_ << "\n";
  for (const char* level : kLevels) {
    auto t = tables_.find(level);
    if (t == tables_.end()) continue;
    for (const auto& [key, cell] : t->second) {
      const size_t space = key.find(' ');
      out << level << "\t" << key.substr(0, space) << "\t" << key.substr(space + 1) << "\t"
          << FormatFixed(cell.offset_s * 1000, 3) << "\t" << cell.count << "\n";
    }
  }
  WriteTextFileAtomically(path, out.str());
}

BoundaryCorrections BoundaryCorrections::Read(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open the boundary corrections");
  return Read(in, path);
}

BoundaryCorrections BoundaryCorrections::Read(std::istream& in, const std::filesystem::path& path) {
  BoundaryCorrections c;
  std::string line;
  size_t line_no = 0;
  bool magic = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1) {
      if (line != kMagic) {
        ThrowFieldError(path.string(), "line 1", std::string("'") + kMagic + "'",
                        "'" + line.substr(0, 60) + "'");
      }
      magic = true;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string level, left, right, offset, count;
    if (!std::getline(f, level, '\t') || !std::getline(f, left, '\t') ||
        !std::getline(f, right, '\t') || !std::getline(f, offset, '\t') ||
        !std::getline(f, count)) {
      ThrowFieldError(path.string(), "line " + std::to_string(line_no),
                      "level, left, right, offset_ms and count separated by tabs", line);
    }
    double ms_value = 0, n_value = 0;
    const bool ok = ParseNumber(offset, ms_value) && ParseNumber(count, n_value);
    const double* ms = &ms_value;
    const double* n = &n_value;
    // The count is held as an int: a whole number of boundaries up to 10^9.
    if (!ok || !std::isfinite(*ms) || std::abs(*ms) > 1000 || !(*n >= 0) || *n > 1e9 ||
        *n != std::floor(*n)) {
      ThrowFieldError(path.string(), "line " + std::to_string(line_no),
                      "an offset in ms (|offset| <= 1000) and a count (a whole number up to 1e9)",
                      offset + ", " + count);
    }
    if (level == "global") {
      c.global_s_ = *ms / 1000;
      c.trained_ = static_cast<size_t>(*n);
      continue;
    }
    bool known = false;
    for (const char* l : kLevels) known |= level == l;
    if (!known) {
      ThrowFieldError(path.string(), "line " + std::to_string(line_no),
                      "level global, class, phone-class or class-phone", "'" + level + "'");
    }
    c.tables_[level][left + " " + right] = {*ms / 1000, static_cast<int>(*n)};
  }
  if (!magic) ThrowFieldError(path.string(), "line 1", kMagic, "an empty file");
  return c;
}

}  // namespace facemo::preprocess
