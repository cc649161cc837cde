// Gap filling and spike removal (facemo-clean; docs/clean.md). Methods: cubic Hermite
// interpolation along time (what vendors call spline fill), rigid-body fill of a rigid marker from
// the other rigid markers, and a low-rank (PCA) fill from the markers that move with it. "auto"
// picks per gap the method with the smallest error on known frames hidden next to it. Every
// filled sample keeps its provenance flags; gaps longer than max_gap_frames stay gaps.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/markers.h"
#include "core/progress.h"

namespace facemo::preprocess {

enum class FillMethod { kAuto, kSpline, kRigid, kPca };
const char* FillMethodName(FillMethod m);  // "auto", "spline", "rigid", "pca"

struct CleanOptions {
  FillMethod method = FillMethod::kAuto;
  int max_gap_frames = 60;    // longer gaps are left as they are: nothing is invented there
  bool remove_spikes = true;  // detect single-frame spikes and refill them
  double spike_factor = 5.0;  // spike: |second difference| above this many times its median
  double spike_min_mm =
      2.0;              // ... and above this (so that a still marker's tiny median cannot trigger)
  int pca_rank = 6;     // components of the low-rank fill
  int pca_donors = 10;  // markers most correlated with the gap's marker used as donors
  double pca_window_s = 20.0;  // donors and components learnt from frames this near the gap
  int hidden_windows = 4;      // auto: known stretches hidden on each side of a gap to test methods
  std::vector<std::string> rigid_markers = {"NOSE_TIP", "NOSE_BRIDGE", "EYE_IN_L",
                                            "EYE_IN_R", "EYE_OUT_L",   "EYE_OUT_R",
                                            "HEAD_L",   "HEAD_C",      "HEAD_R"};
  void Check() const;
};

struct GapReport {
  std::string marker;
  int64_t first_frame_index = 0;
  int64_t frames = 0;
  std::string method;  // the method used, or "none" (too long, or no method applicable)
  double estimated_rms_mm =
      0;               // auto: the chosen method's error on hidden known frames (0 if untested)
  bool spike = false;  // the gap is a removed spike
  std::map<std::string, double> hidden_rms_mm;  // auto: every tested method's hidden-frame error
};

struct CleanReport {
  std::vector<GapReport> gaps;
  int64_t spikes_removed = 0;
  int64_t samples_filled = 0;
  int64_t gaps_left = 0;
};

// Cleans in place.
CleanReport Clean(MarkerTrajectories& markers, const CleanOptions& options,
                  Progress& progress = Progress::Silent());

}  // namespace facemo::preprocess
