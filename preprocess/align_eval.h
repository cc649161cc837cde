// Phone alignment accuracy: a hypothesis's phone boundaries against a reference's, after the two
// phone sequences are matched by dynamic programming (so another phone set, an inserted pause or a
// different pronunciation does not shift every later comparison). docs/align.md.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/labels.h"
#include "core/phonesets.h"

namespace facemo::preprocess {

// A label file in any format facemo reads: Praat TextGrid (tier `tier`), facemo/Haskins
// "start end label" in seconds, HTK .lab (100 ns units), Festival .segs, facemo-alignment JSON.
enum class LabelFormat { kAuto, kTextGrid, kSeconds, kHtk, kFestivalSegs, kAlignmentJson };
std::optional<LabelFormat> LabelFormatFromName(const std::string& name);

struct PhoneFile {
  std::filesystem::path path;
  LabelFormat format = LabelFormat::kAuto;  // kAuto: by extension (.TextGrid, .segs, .json,
                                            // .lab: HTK when its times are integers > 10^4)
  std::string tier = "phones";              // TextGrid and JSON tier
  PhoneSet phone_set = PhoneSet::kArpabet;
};

// Phones in ARPAbet, pauses ("sil", "sp", "pau", "", "#", ...) as "sil".
std::vector<TimedLabel> ReadPhones(const PhoneFile& f);

// One compared boundary: the hypothesis phones on either side of it ("sil" for a pause or the
// file's edge) and the error.
struct BoundaryError {
  std::string left, right;
  double error_s = 0.0;  // hypothesis - reference
};

struct BoundaryEvaluation {
  int files = 0;
  int reference_phones = 0;  // non-pause phones
  int substitutions = 0, deletions = 0, insertions = 0;
  double phone_error_rate = 0.0;  // (S + D + I) / reference_phones
  std::vector<double> errors_s;   // signed hypothesis - reference, one per compared boundary
  std::vector<BoundaryError> boundaries;  // the same, with the phones around each
  double mean_abs_ms = 0.0, median_abs_ms = 0.0, mean_signed_ms = 0.0;
  double within_10ms = 0.0, within_20ms = 0.0, within_25ms = 0.0, within_50ms = 0.0;  // fractions

  void Add(const BoundaryEvaluation& other);  // pools files; call Finish() after
  void Finish();                              // recomputes the summary numbers from errors_s
};

// Boundaries compared: the start of every reference phone that the matching pairs with a
// hypothesis phone, and the end of such a phone when a pause or the end of the file follows it.
BoundaryEvaluation EvaluateBoundaries(const std::vector<TimedLabel>& reference,
                                      const std::vector<TimedLabel>& hypothesis);

std::string BoundaryEvaluationJson(const BoundaryEvaluation& e);

}  // namespace facemo::preprocess
