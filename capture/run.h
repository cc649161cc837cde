// The capture stage as a typed call (what facemo-capture runs): RunCaptureOptions says where the
// markers come from, which devices and trigger join them and where the take goes; RunCapture
// opens them, waits for a Vicon capture start when asked, records until the take ends, a stop
// broadcast, a signal (`interrupted`) or an error, and returns the statistics and the take's
// folder. RunRecover finalises a take a crash left as SESSION/TAKE.partial.
#pragma once

#include <atomic>
#include <filesystem>
#include <string>

#include "capture/capture.h"

namespace facemo::capture {

struct RunCaptureOptions {
  std::string source;   // mks1://HOST:PORT, qtm://HOST[:PORT], replay:PATH (drivers::OpenSource)
  std::string session;  // created if missing
  std::string take;     // SESSION/TAKE; empty with a trigger: named after its capture start
  std::string pace = "realtime";  // of a replay: realtime or fast
  double reconnect_s = 5;
  std::string video;
  std::string usb_timecode, usb_pedal;  // capture/devices.h selectors, "" = none
  std::string trigger;                  // vicon[:PORT][@HOST,...], "" = none
  CaptureOptions capture;               // duration, silence timeout, sync interval, status
  void Check() const;                   // throws facemo::UsageError naming the option
};

struct RunCaptureSummary {
  CaptureStats stats;
  std::filesystem::path folder;  // SESSION/TAKE
  // Set when the take ended on an error of the source or the disk: what happened, and that the
  // frames before it are kept in the take (the caller reports the take, then fails).
  std::string error;
};

// Throws facemo::Error when nothing could be recorded (the take exists, a device or the source
// cannot be opened) or facemo::UsageError.
RunCaptureSummary RunCapture(RunCaptureOptions options, const std::atomic<bool>& interrupted);

// take: SESSION/TAKE or SESSION/TAKE.partial, either naming the unfinished capture.
RunCaptureSummary RunRecover(const std::filesystem::path& take, const std::filesystem::path& video);

}  // namespace facemo::capture
