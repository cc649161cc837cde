#include "preprocess/align_eval.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/phonesets.h"
#include "core/textgrid.h"

namespace facemo::preprocess {
namespace {

LabelFormat Detect(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".TextGrid" || ext == ".textgrid") return LabelFormat::kTextGrid;
  if (ext == ".segs") return LabelFormat::kFestivalSegs;
  if (ext == ".json") return LabelFormat::kAlignmentJson;
  return LabelFormat::kSeconds;
}

}  // namespace

std::optional<LabelFormat> LabelFormatFromName(const std::string& name) {
  if (name == "auto") return LabelFormat::kAuto;
  if (name == "textgrid") return LabelFormat::kTextGrid;
  if (name == "seconds" || name == "lab") return LabelFormat::kSeconds;
  if (name == "htk") return LabelFormat::kHtk;
  if (name == "segs") return LabelFormat::kFestivalSegs;
  if (name == "json") return LabelFormat::kAlignmentJson;
  return std::nullopt;
}

std::vector<TimedLabel> ReadPhones(const PhoneFile& f) {
  LabelFormat format = f.format == LabelFormat::kAuto ? Detect(f.path) : f.format;
  std::vector<TimedLabel> labels;
  switch (format) {
    case LabelFormat::kTextGrid: {
      const TextGrid grid = ReadTextGrid(f.path);
      const TextGridTier* tier = grid.Find(f.tier);
      if (tier == nullptr) {
        std::string names;
        for (const auto& t : grid.tiers) names += (names.empty() ? "" : ", ") + t.name;
        ThrowFieldError(f.path.string(), "tier", "a tier named '" + f.tier + "'", "tiers " + names);
      }
      labels = tier->items;
      break;
    }
    case LabelFormat::kFestivalSegs:
      labels = ReadFestivalSegs(f.path);
      break;
    case LabelFormat::kHtk:
      labels = ReadHtkLabels(f.path);
      break;
    case LabelFormat::kAlignmentJson: {
      const auto j = ReadJsonFile(f.path);
      JsonFields fields(j, f.path.string());
      fields.CheckVersion("facemo-alignment", 1);
      if (!j.contains(f.tier) || !j[f.tier].is_array()) {
        ThrowFieldError(f.path.string(), f.tier, "an array of units", "none");
      }
      for (const auto& u : j[f.tier]) {
        if (!u.is_object() || !u.contains("start_s") || !u["start_s"].is_number() ||
            !u.contains("end_s") || !u["end_s"].is_number() || !u.contains("label") ||
            !u["label"].is_string()) {
          ThrowFieldError(f.path.string(), f.tier, "units with start_s, end_s and label", u.dump());
        }
        labels.push_back(
            {u["start_s"].get<double>(), u["end_s"].get<double>(), u["label"].get<std::string>()});
      }
      break;
    }
    case LabelFormat::kSeconds:
    case LabelFormat::kAuto: {
      labels = ReadLabelFile(f.path);
      // HTK writes integer times in 100 ns units: an "end" of more than 10^4 "seconds" (almost
      // three hours) in a .lab of integers is HTK's.
      bool integers = !labels.empty();
      double max_end = 0;
      for (const auto& l : labels) {
        integers &= l.end_s == std::floor(l.end_s) && l.start_s == std::floor(l.start_s);
        max_end = std::max(max_end, l.end_s);
      }
      if (f.format == LabelFormat::kAuto && integers && max_end > 1e4) {
        labels = ReadHtkLabels(f.path);
      }
      break;
    }
  }
  for (auto& l : labels) {
    if (IsPauseLabel(l.label)) {
      l.label = "sil";
      continue;
    }
    auto arpabet = ToArpabet(f.phone_set, l.label);
    l.label = arpabet ? *arpabet : l.label;
    if (IsPauseLabel(l.label)) l.label = "sil";
  }
  // Adjacent pauses are one pause.
  std::vector<TimedLabel> merged;
  for (auto& l : labels) {
    if (!merged.empty() && merged.back().label == "sil" && l.label == "sil") {
      merged.back().end_s = l.end_s;
    } else {
      merged.push_back(std::move(l));
    }
  }
  return merged;
}

BoundaryEvaluation EvaluateBoundaries(const std::vector<TimedLabel>& reference,
                                      const std::vector<TimedLabel>& hypothesis) {
  std::vector<size_t> r, h;  // indices of non-pause phones
  for (size_t i = 0; i < reference.size(); ++i) {
    if (reference[i].label != "sil") r.push_back(i);
  }
  for (size_t i = 0; i < hypothesis.size(); ++i) {
    if (hypothesis[i].label != "sil") h.push_back(i);
  }
  // Edit distance, with a small cost for distance in time so that ties pair phones that overlap.
  const size_t n = r.size(), m = h.size();
  constexpr double kTimeWeight = 1e-3;  // per second: never outweighs one edit
  std::vector<double> cost((n + 1) * (m + 1));
  std::vector<char> move((n + 1) * (m + 1));
  auto at = [&](size_t i, size_t j) { return i * (m + 1) + j; };
  for (size_t i = 0; i <= n; ++i) {
    for (size_t j = 0; j <= m; ++j) {
      if (i == 0 && j == 0) {
        cost[0] = 0;
        continue;
      }
      double best = 1e300;
      char mv = 0;
      if (i > 0 && j > 0) {
        const auto& a = reference[r[i - 1]];
        const auto& b = hypothesis[h[j - 1]];
        const double mid = std::abs((a.start_s + a.end_s) - (b.start_s + b.end_s)) / 2;
        const double c = cost[at(i - 1, j - 1)] + (a.label == b.label ? 0.0 : 1.0) +
                         kTimeWeight * std::min(mid, 10.0);
        if (c < best) best = c, mv = 'd';
      }
      if (i > 0 && cost[at(i - 1, j)] + 1 < best) best = cost[at(i - 1, j)] + 1, mv = 'r';
      if (j > 0 && cost[at(i, j - 1)] + 1 < best) best = cost[at(i, j - 1)] + 1, mv = 'h';
      cost[at(i, j)] = best;
      move[at(i, j)] = mv;
    }
  }
  BoundaryEvaluation e;
  e.files = 1;
  e.reference_phones = static_cast<int>(n);
  std::vector<std::pair<size_t, size_t>> pairs;  // reference index, hypothesis index
  for (size_t i = n, j = m; i > 0 || j > 0;) {
    const char mv = move[at(i, j)];
    if (mv == 'd') {
      const auto& a = reference[r[i - 1]];
      const auto& b = hypothesis[h[j - 1]];
      if (a.label != b.label) ++e.substitutions;
      pairs.emplace_back(r[i - 1], h[j - 1]);
      --i, --j;
    } else if (mv == 'r') {
      ++e.deletions;
      --i;
    } else {
      ++e.insertions;
      --j;
    }
  }
  std::reverse(pairs.begin(), pairs.end());
  auto label = [&](size_t i, int step) -> std::string {
    const long j = static_cast<long>(i) + step;
    if (j < 0 || j >= static_cast<long>(hypothesis.size())) return "sil";
    return hypothesis[j].label;
  };
  for (const auto& [ri, hi] : pairs) {
    e.boundaries.push_back(
        {label(hi, -1), hypothesis[hi].label, hypothesis[hi].start_s - reference[ri].start_s});
    const bool pause_or_end_follows =
        ri + 1 == reference.size() || reference[ri + 1].label == "sil";
    if (pause_or_end_follows) {
      e.boundaries.push_back(
          {hypothesis[hi].label, label(hi, 1), hypothesis[hi].end_s - reference[ri].end_s});
    }
  }
  for (const auto& b : e.boundaries) e.errors_s.push_back(b.error_s);
  e.Finish();
  return e;
}

void BoundaryEvaluation::Add(const BoundaryEvaluation& o) {
  files += o.files;
  reference_phones += o.reference_phones;
  substitutions += o.substitutions;
  deletions += o.deletions;
  insertions += o.insertions;
  errors_s.insert(errors_s.end(), o.errors_s.begin(), o.errors_s.end());
  boundaries.insert(boundaries.end(), o.boundaries.begin(), o.boundaries.end());
}

void BoundaryEvaluation::Finish() {
  phone_error_rate =
      reference_phones
          ? static_cast<double>(substitutions + deletions + insertions) / reference_phones
          : 0.0;
  std::vector<double> abs_ms;
  double signed_sum = 0;
  for (double v : errors_s) {
    abs_ms.push_back(std::abs(v) * 1000);
    signed_sum += v * 1000;
  }
  const double count = static_cast<double>(abs_ms.size());
  auto within = [&](double ms) {
    if (abs_ms.empty()) return 0.0;
    return std::count_if(abs_ms.begin(), abs_ms.end(), [&](double a) { return a <= ms; }) / count;
  };
  within_10ms = within(10);
  within_20ms = within(20);
  within_25ms = within(25);
  within_50ms = within(50);
  mean_abs_ms = mean_signed_ms = median_abs_ms = 0;
  if (!abs_ms.empty()) {
    double sum = 0;
    for (double a : abs_ms) sum += a;
    mean_abs_ms = sum / count;
    mean_signed_ms = signed_sum / count;
    std::sort(abs_ms.begin(), abs_ms.end());
    const size_t k = abs_ms.size() / 2;
    median_abs_ms = abs_ms.size() % 2 ? abs_ms[k] : (abs_ms[k - 1] + abs_ms[k]) / 2;
  }
}

std::string BoundaryEvaluationJson(const BoundaryEvaluation& e) {
  nlohmann::ordered_json j;
  j["format"] = "facemo-align-evaluation";
  j["version"] = 1;
  j["files"] = e.files;
  j["reference_phones"] = e.reference_phones;
  j["boundaries"] = e.errors_s.size();
  j["mean_abs_ms"] = e.mean_abs_ms;
  j["median_abs_ms"] = e.median_abs_ms;
  j["mean_signed_ms"] = e.mean_signed_ms;
  j["within_10ms"] = e.within_10ms;
  j["within_20ms"] = e.within_20ms;
  j["within_25ms"] = e.within_25ms;
  j["within_50ms"] = e.within_50ms;
  j["phone_error_rate"] = e.phone_error_rate;
  j["substitutions"] = e.substitutions;
  j["deletions"] = e.deletions;
  j["insertions"] = e.insertions;
  return j.dump(1) + "\n";
}

}  // namespace facemo::preprocess
