#include "core/timecode.h"

#include <cstdio>

#include "core/error.h"

namespace facemo {

const char* TimecodeStandardName(TimecodeStandard s) {
  switch (s) {
    case TimecodeStandard::k24:
      return "24";
    case TimecodeStandard::k25:
      return "25";
    case TimecodeStandard::k2997Drop:
      return "29.97df";
    case TimecodeStandard::k2997NonDrop:
      return "29.97ndf";
    case TimecodeStandard::k30:
      return "30";
  }
  return "30";
}

std::optional<TimecodeStandard> TimecodeStandardFromName(const std::string& name) {
  for (TimecodeStandard s :
       {TimecodeStandard::k24, TimecodeStandard::k25, TimecodeStandard::k2997Drop,
        TimecodeStandard::k2997NonDrop, TimecodeStandard::k30}) {
    if (name == TimecodeStandardName(s)) return s;
  }
  return std::nullopt;
}

int NominalFramesPerSecond(TimecodeStandard s) {
  switch (s) {
    case TimecodeStandard::k24:
      return 24;
    case TimecodeStandard::k25:
      return 25;
    default:
      return 30;
  }
}

double FramesPerSecond(TimecodeStandard s) {
  if (s == TimecodeStandard::k2997Drop || s == TimecodeStandard::k2997NonDrop) {
    return 30000.0 / 1001.0;
  }
  return NominalFramesPerSecond(s);
}

namespace {
constexpr int64_t kDropFramesPerMinute = 30 * 60 - 2;                       // 1798
constexpr int64_t kDropFramesPer10Minutes = 10 * kDropFramesPerMinute + 2;  // 17982
}  // namespace

int64_t Timecode::ToFrameNumber() const {
  const int fps = NominalFramesPerSecond(standard);
  if (hours < 0 || hours > 23 || minutes < 0 || minutes > 59 || seconds < 0 || seconds > 59 ||
      frames < 0 || frames >= fps) {
    throw Error("timecode " + ToString() + ": expected HH<24, MM<60, SS<60, FF<" +
                std::to_string(fps));
  }
  const int64_t total_minutes = 60 * hours + minutes;
  int64_t n = (total_minutes * 60 + seconds) * fps + frames;
  if (standard == TimecodeStandard::k2997Drop) {
    if (seconds == 0 && frames < 2 && minutes % 10 != 0) {
      throw Error("timecode " + ToString() +
                  ": frame labels 00 and 01 do not exist in drop-frame "
                  "minutes not divisible by ten");
    }
    n -= 2 * (total_minutes - total_minutes / 10);
  }
  return n;
}

Timecode Timecode::FromFrameNumber(int64_t n, TimecodeStandard standard) {
  Timecode tc;
  tc.standard = standard;
  const int fps = NominalFramesPerSecond(standard);
  if (standard == TimecodeStandard::k2997Drop) {
    const int64_t tens = n / kDropFramesPer10Minutes;
    int64_t rem = n % kDropFramesPer10Minutes;
    // The first minute of each ten keeps all its labels; the other nine skip two each.
    if (rem >= 2)
      n += 18 * tens + 2 * ((rem - 2) / kDropFramesPerMinute);
    else
      n += 18 * tens;
  }
  const int64_t per_day = 24LL * 3600 * fps;
  n %= per_day;
  if (n < 0) n += per_day;
  tc.frames = static_cast<int>(n % fps);
  tc.seconds = static_cast<int>((n / fps) % 60);
  tc.minutes = static_cast<int>((n / (60LL * fps)) % 60);
  tc.hours = static_cast<int>(n / (3600LL * fps));
  return tc;
}

double Timecode::ToSeconds() const {
  const double frame =
      static_cast<double>(ToFrameNumber()) +
      (subframes_per_frame > 1 ? static_cast<double>(subframe) / subframes_per_frame : 0.0);
  return frame / FramesPerSecond(standard);
}

std::string Timecode::ToString() const {
  char buf[64];
  const char sep = standard == TimecodeStandard::k2997Drop ? ';' : ':';
  if (subframes_per_frame > 1) {
    std::snprintf(buf, sizeof buf, "%02d:%02d:%02d%c%02d.%d", hours, minutes, seconds, sep, frames,
                  subframe);
  } else {
    std::snprintf(buf, sizeof buf, "%02d:%02d:%02d%c%02d", hours, minutes, seconds, sep, frames);
  }
  return buf;
}

Timecode Timecode::Parse(const std::string& text, TimecodeStandard standard,
                         int subframes_per_frame) {
  Timecode tc;
  tc.standard = standard;
  tc.subframes_per_frame = subframes_per_frame < 1 ? 1 : subframes_per_frame;
  char sep = 0;
  int consumed = 0;
  if (std::sscanf(text.c_str(), "%2d:%2d:%2d%c%2d%n", &tc.hours, &tc.minutes, &tc.seconds, &sep,
                  &tc.frames, &consumed) != 5 ||
      (sep != ':' && sep != ';')) {
    throw Error("timecode '" + text + "': expected HH:MM:SS:FF or HH:MM:SS;FF");
  }
  const std::string rest = text.substr(static_cast<size_t>(consumed));
  if (!rest.empty()) {
    int sub = 0, used = 0;
    if (std::sscanf(rest.c_str(), ".%d%n", &sub, &used) != 1 ||
        used != static_cast<int>(rest.size()) || sub < 0 || sub >= tc.subframes_per_frame) {
      throw Error("timecode '" + text + "': expected an optional '.subframe' below " +
                  std::to_string(tc.subframes_per_frame) + " after the frames");
    }
    tc.subframe = sub;
  }
  tc.ToFrameNumber();  // validates ranges
  return tc;
}

}  // namespace facemo
