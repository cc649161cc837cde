// Audio-offset sync (facemo-sync): where OTHER's audio sits in REF's time, and how fast OTHER's
// clock runs against REF's. GCC-PHAT (generalised cross-correlation with phase-transform
// weighting, Knapp & Carter 1976), coarse to fine: a whole-signal correlation at a low rate finds
// the offset to a few samples, then windows along OTHER are correlated at the full rate against
// the predicted stretch of REF, each peak refined to a fraction of a sample by a parabola; a
// weighted line through the window offsets gives the offset at OTHER's first sample and the drift.
// Format of the result: docs/formats/sync-json.md.
#pragma once

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/media.h"
#include "core/progress.h"

namespace facemo::preprocess {

struct SyncOptions {
  int rate_hz = 48000;            // analysis rate: both files are decoded and resampled to it
  double window_s = 0.25;         // fine-stage window along OTHER (short: drift smears long ones)
  int max_windows = 64;           // at most this many windows, spread evenly along OTHER
  double max_drift_ppm = 300.0;   // search margin of the fine stage grows with this
  bool use_timecode = true;       // files that both carry a time of day (BWF, container timecode)
  bool keep_codec_delay = false;  // decode without dropping encoder delay (to measure it)
  // Search only offsets within near_radius_s of near_s (a prior, e.g. from timecode); NaN: all.
  double near_s = std::numeric_limits<double>::quiet_NaN();
  double near_radius_s = 0.05;
  void Check() const;  // throws facemo::UsageError naming the field
};

struct SyncCandidate {
  double offset_s = 0.0;
  double score = 0.0;  // GCC-PHAT peak height (coarse stage)
};

struct SyncWindow {
  double other_time_s = 0.0;  // centre of the window in OTHER's time
  double offset_s = 0.0;      // local offset: REF time minus OTHER time there
  double score = 0.0;         // peak height against the window's next-best peak
  bool used = false;          // kept by the robust line fit
};

struct SyncResult {
  // "gcc-phat"; "timecode" (two Broadcast WAV time references: exact, nothing correlated);
  // "timecode+gcc-phat" (a container timecode placed OTHER to within a frame, the correlation
  // searched only there and refined to a fraction of a sample).
  std::string method;
  double offset_s = 0.0;        // time in REF at which OTHER's first sample sits (> 0: OTHER later)
  double offset_samples = 0.0;  // the same at rate_hz
  int rate_hz = 0;
  double drift_ppm =
      0.0;  // OTHER's clock runs fast by this much (REF seconds per OTHER second - 1, negated)
  bool drift_measured = false;  // false when OTHER is too short or too quiet to fit a line
  double drift_sd_ppm = 0.0;    // standard error of drift_ppm from the scatter of the windows
  double confidence = 0.0;      // coarse peak over the next-best peak (> 2: unambiguous)
  bool ambiguous() const { return confidence < 1.5; }  // then check the candidates
  std::vector<SyncCandidate> candidates;               // the best coarse peaks, best first
  std::vector<SyncWindow> windows;
  double ref_duration_s = 0.0, other_duration_s = 0.0;
  // Stream start times the containers declare (e.g. an MP3's encoder delay), for information:
  // FFmpeg already drops the delay it knows of unless keep_codec_delay.
  double ref_start_time_s = 0.0, other_start_time_s = 0.0;
  // The time references read (method timecode*), and the offset they alone give.
  std::optional<MediaTimecode> ref_timecode, other_timecode;
  std::optional<double> timecode_offset_s;
};

// Sync of two mono signals at the same rate.
SyncResult SyncSignals(const std::vector<float>& ref, const std::vector<float>& other, int rate_hz,
                       const SyncOptions& options = {}, Progress& progress = Progress::Silent());

// Decodes both files with FFmpeg (any media with audio) and syncs them.
SyncResult SyncFiles(const std::filesystem::path& ref, const std::filesystem::path& other,
                     const SyncOptions& options = {}, Progress& progress = Progress::Silent());

// sync.json, format "facemo-sync" version 1.
nlohmann::json SyncToJson(const SyncResult& r, const std::filesystem::path& ref,
                          const std::filesystem::path& other);
SyncResult SyncFromJson(const nlohmann::json& j, const std::string& source);

}  // namespace facemo::preprocess
