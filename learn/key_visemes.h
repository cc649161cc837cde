// Key viseme shapes (paper Sec. VI-A), extracted from the mocap instead of sculpted (the paper's
// future work): for every class of the phoneme-to-viseme table (core/visemes.h, editable), the
// mean marker configuration at the middle of the class's phones in the neutral takes, with the
// recorded frame nearest that mean (the medoid) and the spread around it. File format:
// docs/formats/key-visemes.md.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/visemes.h"
#include "learn/expression_space.h"

namespace facemo::learn {

struct KeyViseme {
  std::vector<std::string> phones;  // the class's phones that were seen
  int samples = 0;                  // phone middles averaged
  Eigen::VectorXd mean_mm;          // 3 x markers
  std::string medoid_take;          // the recorded frame nearest the mean
  int64_t medoid_frame = -1;
  double spread_mm = 0.0;  // RMS distance of the samples from the mean, per marker
};

struct KeyVisemes {
  std::vector<std::string> markers;
  VisemeTable table;
  std::map<std::string, KeyViseme> visemes;  // by class; classes never seen are absent
  Eigen::VectorXd neutral_mean_mm;           // mean of every valid neutral frame (the origin
                                             // key shapes are offsets from in synthesis)
  std::vector<std::string> unseen;           // classes without samples
  // Phone durations in the neutral takes (s), by ARPAbet phone and "sil": synthesis from text
  // alone times its phones with them. Absent in files written before they were added.
  struct Duration {
    double mean_s = 0.0;
    double sd_s = 0.0;
    int count = 0;
  };
  std::map<std::string, Duration> durations;

  // The key shape of a phone (its class's mean); nullptr if its class was not seen.
  const KeyViseme* ForPhone(const std::string& phone) const;
  void Write(const std::filesystem::path& path) const;  // JSON, atomic
  static KeyVisemes Read(const std::filesystem::path& path);
  // The same from JSON already parsed; `source` names the file in messages.
  static KeyVisemes FromJson(const nlohmann::json& j, const std::string& source);
};

// takes: neutral takes with every marker (ReadFaceTake with nothing excluded).
KeyVisemes ExtractKeyVisemes(const std::vector<FaceTake>& takes, const VisemeTable& table);

}  // namespace facemo::learn
