// Boundary-specific corrections for HMM alignment: an HMM aligner places the boundary between
// two phones with a bias that depends on what the phones are (the end of a vowel before an
// approximant early, the start of an affricate late, ...). Learned from alignments against
// reference labels, the bias is subtracted. The model is hierarchical, each level shrunk towards
// the one above by its count (k = 5): a global offset, the pair of broad classes (vowel, stop,
// fricative, affricate, nasal, approximant, pause), then the left phone with the right class and
// the left class with the right phone. File format: docs/formats/boundary-corrections.md.
#pragma once

#include <filesystem>
#include <istream>
#include <map>
#include <string>
#include <vector>

#include "preprocess/align_eval.h"

namespace facemo::preprocess {

class BoundaryCorrections {
 public:
  // Learns from boundaries of alignments made without corrections.
  static BoundaryCorrections Train(const std::vector<BoundaryError>& boundaries,
                                   double shrinkage = 5.0);
  // Throws facemo::Error naming the file, the line and what was expected.
  static BoundaryCorrections Read(const std::filesystem::path& path);
  // The same from a stream (the file's bytes in memory); `path` names it in messages.
  static BoundaryCorrections Read(std::istream& in, const std::filesystem::path& path);
  void Write(const std::filesystem::path& path, const std::string& provenance) const;  // atomic
  // The table shipped with facemo, learned on the synthetic performer's Festival (kal_diphone)
  // speech: for the performer's takes only. On real speech it makes boundaries worse (measured in
  // docs/align.md): learn a table from labelled recordings of your own instead.
  static std::filesystem::path FestivalTablePath();

  // Seconds to subtract from a boundary between phones `left` and `right` (ARPAbet, "sil").
  double Offset(const std::string& left, const std::string& right) const;
  size_t boundaries_trained() const { return trained_; }

 private:
  struct Cell {
    double offset_s = 0.0;
    int count = 0;
  };
  double global_s_ = 0.0;
  size_t trained_ = 0;
  // level -> "left right" -> cell. Levels: "class", "phone-class", "class-phone".
  std::map<std::string, std::map<std::string, Cell>> tables_;
};

}  // namespace facemo::preprocess
