// The core data model of marker motion: trajectories with provenance, analog channels, events.
//
// Units and layout are fixed across the whole project:
//   positions  mm, right-handed, as the rig delivers them (no axis swap on import);
//   time       frame index (int64, 0-based inside the take) plus first_frame for the rig's count;
//   layout     frame-major: sample (frame f, marker m) is element f * marker_count + m.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/timecode.h"

namespace facemo {

// Per-sample provenance bits. A sample keeps its bits through every later stage.
enum SampleFlag : uint8_t {
  kSampleOccluded = 1 << 0,      // no measurement (gap); position is meaningless unless filled
  kSampleFilled = 1 << 1,        // value computed from other markers (rigid-body / low-rank fill)
  kSampleInterpolated = 1 << 2,  // value interpolated along time (spline) inside a gap
  kSampleSpike = 1 << 3,         // the measured value was detected as a spike and replaced
};

// True if the sample holds a usable position: measured, or filled/interpolated.
inline bool SampleHasPosition(uint8_t flags) {
  return (flags & kSampleOccluded) == 0 || (flags & (kSampleFilled | kSampleInterpolated)) != 0;
}

// Marker trajectories of one take. Stored as float: at 1 m from the origin float keeps 0.06 um,
// far below marker noise, and halves memory against double for 100k-frame takes.
struct MarkerTrajectories {
  std::vector<std::string> labels;  // marker_count labels, unique within a take
  double rate_hz = 0.0;             // frame rate
  int64_t first_frame = 1;          // the rig's frame number of frame index 0 (C3D counts from 1)
  int64_t frame_count = 0;

  std::vector<float> positions_mm;    // frame_count * marker_count * 3: x, y, z in mm
  std::vector<float> residuals_mm;    // frame_count * marker_count: fit residual, mm; -1 = none
  std::vector<uint8_t> camera_masks;  // frame_count * marker_count: bit i = camera i+1 saw it
  std::vector<uint8_t> flags;         // frame_count * marker_count: SampleFlag bits

  int marker_count() const { return static_cast<int>(labels.size()); }
  size_t sample_index(int64_t frame, int marker) const {
    return static_cast<size_t>(frame) * labels.size() + static_cast<size_t>(marker);
  }
  // Allocates every per-sample array for frame_count x labels.size(), all samples occluded.
  void Resize(int64_t frames);

  Eigen::Vector3f position(int64_t frame, int marker) const {
    const float* p = &positions_mm[sample_index(frame, marker) * 3];
    return {p[0], p[1], p[2]};
  }
  void set_position(int64_t frame, int marker, const Eigen::Vector3f& p_mm);

  // Index of a label, or -1.
  int FindMarker(const std::string& label) const;

  // Fraction of samples that carry no usable position.
  double GapFraction() const;

  // Throws facemo::Error if array sizes disagree with labels x frame_count (context: what).
  void Validate(const std::string& what) const;
};

// Analog channels sampled at an integer multiple of the frame rate.
struct AnalogChannels {
  std::vector<std::string> labels;  // channel_count labels
  std::vector<std::string> units;   // channel_count units (e.g. "V", "N")
  double rate_hz = 0.0;
  int64_t sample_count = 0;
  std::vector<float> values;  // sample_count * channel_count, sample-major, in units

  int channel_count() const { return static_cast<int>(labels.size()); }
};

enum class EventKind { kTakeStart, kTakeStop, kMark, kOther };
const char* EventKindName(EventKind kind);
EventKind EventKindFromName(const std::string& name);  // unknown names give kOther

struct Event {
  EventKind kind = EventKind::kMark;
  double time_s = 0.0;  // seconds from frame index 0 of the take
  std::string label;    // e.g. "Foot Strike", "take start", "pedal"
  std::string context;  // e.g. "Left", "General"
  std::string subject;
  std::string description;
};

}  // namespace facemo
