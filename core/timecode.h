// SMPTE timecode (SMPTE ST 12-1) with the subframe that mocap rigs add (Vicon DataStream:
// subframe index within one timecode frame, e.g. 0..3 at 120 Hz against 30 fps timecode).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace facemo {

enum class TimecodeStandard { k24, k25, k2997Drop, k2997NonDrop, k30 };

// "24", "25", "29.97df", "29.97ndf", "30" (the names used in take.json and mks1).
const char* TimecodeStandardName(TimecodeStandard s);
std::optional<TimecodeStandard> TimecodeStandardFromName(const std::string& name);
int NominalFramesPerSecond(TimecodeStandard s);  // 24, 25, 30, 30, 30
double FramesPerSecond(TimecodeStandard s);      // 29.97... = 30000/1001 for both 29.97 variants

struct Timecode {
  TimecodeStandard standard = TimecodeStandard::k30;
  int hours = 0, minutes = 0, seconds = 0, frames = 0;
  int subframe = 0;             // 0 .. subframes_per_frame-1
  int subframes_per_frame = 1;  // rig frames per timecode frame (e.g. 4 for 120 Hz on 30 fps)

  // Frames since 00:00:00:00, honouring drop-frame numbering (frames 0,1 skipped each minute
  // except every tenth). Throws facemo::Error for an impossible label (e.g. 00:01:00;00 in df).
  int64_t ToFrameNumber() const;
  static Timecode FromFrameNumber(int64_t frame_number, TimecodeStandard standard);

  // Seconds since midnight of the labelled instant (real time for 29.97 variants).
  double ToSeconds() const;

  // "HH:MM:SS:FF" (";" before frames for drop-frame), plus ".sub" when subframes_per_frame > 1.
  std::string ToString() const;
  // Parses "HH:MM:SS:FF" or "HH:MM:SS;FF", optionally ".sub" with sub < subframes_per_frame;
  // throws facemo::Error naming the text.
  static Timecode Parse(const std::string& text, TimecodeStandard standard,
                        int subframes_per_frame = 1);

  bool operator==(const Timecode&) const = default;
};

}  // namespace facemo
