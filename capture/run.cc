#include "capture/run.h"

#include <chrono>
#include <memory>
#include <optional>
#include <thread>

#include "capture/devices.h"
#include "core/error.h"
#include "core/log.h"
#include "drivers/sources.h"
#include "drivers/vicon_broadcast.h"

namespace facemo::capture {
namespace {

namespace fs = std::filesystem;

void CheckTakeName(const std::string& t) {
  if (t.empty() || t.find('/') != std::string::npos || t == "." || t == "..")
    throw UsageError("--take '" + t + "': expected a folder name");
}

}  // namespace

void RunCaptureOptions::Check() const {
  if (source.empty() || session.empty() || (take.empty() && trigger.empty()))
    throw UsageError("--source, --session and --take (or --trigger) are required (or --recover)");
  if (!take.empty()) CheckTakeName(take);
  if (pace != "realtime" && pace != "fast")
    throw UsageError("--pace: expected realtime or fast, found '" + pace + "'");
  if (!trigger.empty()) drivers::ParseViconTrigger(trigger);
}

RunCaptureSummary RunCapture(RunCaptureOptions o, const std::atomic<bool>& interrupted) {
  o.Check();
  CaptureOptions& c = o.capture;
  c.session = o.session;
  c.take = o.take;
  c.video = o.video;
  if (!o.take.empty()) CheckNewTake(c);
  // USB devices beside the stream: their events are placed on the frames and journalled.
  ExternalEvents external;
  auto usb = OpenUsbDevices(o.usb_timecode, o.usb_pedal, external);
  for (auto& r : usb) r->Start();
  if (!usb.empty()) c.external = &external;
  std::unique_ptr<drivers::CaptureBroadcastListener> listener;
  std::optional<drivers::ViconTrigger> trigger;
  if (!o.trigger.empty()) {
    trigger = drivers::ParseViconTrigger(o.trigger);
    listener = std::make_unique<drivers::CaptureBroadcastListener>(trigger->port, trigger->hosts);
    c.trigger_record = [&listener] { return listener->Record(); };
  }
  auto source = drivers::OpenSource(
      o.source, o.pace == "fast" ? drivers::Pace::kFast : drivers::Pace::kRealtime, o.reconnect_s);
  std::atomic<bool> stop{false}, by_broadcast{false}, done{false};
  std::thread watcher;
  if (listener) {
    LogInfo("waiting for a capture start broadcast on UDP port " + std::to_string(trigger->port));
    const auto start = listener->Next(interrupted);
    if (!start) throw Error("interrupted before a capture start broadcast arrived");
    if (!start->start) throw Error("a capture stop broadcast arrived before any start");
    if (o.take.empty()) o.take = start->name;
    CheckTakeName(o.take);
    c.take = o.take;
    CheckNewTake(c);
    LogInfo("capture start broadcast: " + start->name);
    c.stopped_by_broadcast = &by_broadcast;
    // The stop broadcast of the same capture ends the take.
    watcher = std::thread([&, name = start->name] {
      while (!done && !interrupted) {
        const auto b = listener->Next(done, 0.2);
        if (b && !b->start && b->name == name) {
          by_broadcast = true;
          stop = true;
          return;
        }
      }
    });
  }
  std::thread relay([&] {  // signals reach the capture through `stop`
    while (!done) {
      if (interrupted) stop = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  struct Join {
    std::atomic<bool>& done;
    std::thread& a;
    std::thread& b;
    ~Join() {
      done = true;
      if (a.joinable()) a.join();
      if (b.joinable()) b.join();
    }
  } join{done, watcher, relay};
  RunCaptureSummary summary;
  summary.stats = Capture(*source, c, stop);
  for (auto& r : usb) r->Stop();
  summary.folder = fs::path(o.session) / o.take;
  if (summary.stats.stopped_by.rfind("error", 0) == 0)
    summary.error = summary.stats.stopped_by.substr(7) + " (the " +
                    std::to_string(summary.stats.frames) + " frames before it are kept in " +
                    summary.folder.string() + ")";
  return summary;
}

RunCaptureSummary RunRecover(const fs::path& take, const fs::path& video) {
  fs::path p = take;
  if (p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  const bool partial = name.size() > 8 && name.substr(name.size() - 8) == ".partial";
  // The take the technician asked for, or its .partial folder: either names the capture.
  if (!partial) {
    const fs::path unfinished = p.parent_path() / (name + ".partial");
    if (!fs::exists(unfinished)) {
      throw Error(p.string() + ": no unfinished capture to recover (expected " +
                  unfinished.string() + " with a journal.mks)");
    }
    p = unfinished;
    name += ".partial";
  }
  RunCaptureSummary summary;
  summary.stats = Recover(p, video);
  summary.folder = p.parent_path() / name.substr(0, name.size() - 8);
  return summary;
}

}  // namespace facemo::capture
