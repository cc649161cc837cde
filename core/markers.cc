#include "core/markers.h"

#include "core/error.h"

namespace facemo {

void MarkerTrajectories::Resize(int64_t frames) {
  frame_count = frames;
  const size_t samples = static_cast<size_t>(frames) * labels.size();
  positions_mm.assign(samples * 3, 0.0f);
  residuals_mm.assign(samples, -1.0f);
  camera_masks.assign(samples, 0);
  flags.assign(samples, kSampleOccluded);
}

void MarkerTrajectories::set_position(int64_t frame, int marker, const Eigen::Vector3f& p_mm) {
  float* p = &positions_mm[sample_index(frame, marker) * 3];
  p[0] = p_mm.x();
  p[1] = p_mm.y();
  p[2] = p_mm.z();
}

int MarkerTrajectories::FindMarker(const std::string& label) const {
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == label) return static_cast<int>(i);
  }
  return -1;
}

double MarkerTrajectories::GapFraction() const {
  if (flags.empty()) return 0.0;
  size_t gaps = 0;
  for (uint8_t f : flags) gaps += SampleHasPosition(f) ? 0 : 1;
  return static_cast<double>(gaps) / static_cast<double>(flags.size());
}

void MarkerTrajectories::Validate(const std::string& what) const {
  const size_t samples = static_cast<size_t>(frame_count) * labels.size();
  auto check = [&](const char* field, size_t have, size_t want) {
    if (have != want) {
      ThrowFieldError(what, field, std::to_string(want) + " values", std::to_string(have));
    }
  };
  if (frame_count < 0) ThrowFieldError(what, "frame_count", ">= 0", std::to_string(frame_count));
  check("positions_mm", positions_mm.size(), samples * 3);
  check("residuals_mm", residuals_mm.size(), samples);
  check("camera_masks", camera_masks.size(), samples);
  check("flags", flags.size(), samples);
  if (!(rate_hz > 0.0) && frame_count > 0) {
    ThrowFieldError(what, "rate_hz", "a positive frame rate", std::to_string(rate_hz));
  }
}

const char* EventKindName(EventKind kind) {
  switch (kind) {
    case EventKind::kTakeStart:
      return "take_start";
    case EventKind::kTakeStop:
      return "take_stop";
    case EventKind::kMark:
      return "mark";
    case EventKind::kOther:
      return "other";
  }
  return "other";
}

EventKind EventKindFromName(const std::string& name) {
  if (name == "take_start") return EventKind::kTakeStart;
  if (name == "take_stop") return EventKind::kTakeStop;
  if (name == "mark") return EventKind::kMark;
  return EventKind::kOther;
}

}  // namespace facemo
