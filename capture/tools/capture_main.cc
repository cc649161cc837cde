// facemo-capture: records a take from a live rig (mks1://HOST:PORT) or a replay (replay:PATH)
// crash-safely into SESSION/TAKE; --recover finalises the journal a crash left behind.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>

#include "capture/capture.h"
#include "capture/devices.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"
#include "drivers/vicon_broadcast.h"

using namespace facemo;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

void Report(const capture::CaptureStats& s, const std::string& folder) {
  std::printf("%s\n", folder.c_str());
  std::string dropped;
  for (size_t i = 0; i < s.dropped_frames.size() && i < 20; ++i)
    dropped += (i ? "," : "") + std::to_string(s.dropped_frames[i]);
  if (s.dropped_frames.size() > 20) dropped += ",...";
  LogInfo(std::to_string(s.frames) + " frames (" + s.stopped_by + "), " +
          std::to_string(s.dropped_frames.size()) + " dropped" +
          (dropped.empty() ? "" : " [" + dropped + "]") + ", " + std::to_string(s.reconnects) +
          " reconnects, latency p50 " + FormatFixed(s.latency_p50_ms, 2) + " ms p99 " +
          FormatFixed(s.latency_p99_ms, 2) + " ms, " + FormatFixed(100 * s.labelled_share, 1) +
          " % of marker samples labelled");
}
}  // namespace

int main(int argc, char** argv) {
  Cli cli("capture",
          "Record a take crash-safely from a marker source (mks1://HOST:PORT, replay:FILE.mks, "
          "replay:TAKE_FOLDER) into SESSION/TAKE, or --recover an interrupted one.");
  std::string source_uri, session, take, recover, pace = "realtime";
  capture::CaptureOptions o;
  double reconnect_s = 5;
  auto& app = cli.app();
  app.add_option("--source", source_uri, "mks1://HOST:PORT | replay:PATH");
  app.add_option("--session", session, "session folder (created if missing)");
  app.add_option("--take", take, "take name: the folder SESSION/TAKE");
  app.add_option("--duration", o.duration_s, "stop after this many seconds (0: at the take's end)")
      ->capture_default_str();
  app.add_option("--silence-timeout", o.silence_timeout_s,
                 "end the take when the source sends no frame for this long, s (0: wait)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--pace", pace, "replay pace")
      ->check(CLI::IsMember({"realtime", "fast"}))
      ->capture_default_str();
  app.add_option("--reconnect", reconnect_s, "seconds to keep reconnecting after a disconnect")
      ->capture_default_str();
  app.add_option("--sync-interval", o.sync_interval_s, "journal fsync period, s")
      ->capture_default_str();
  app.add_option("--recover", recover, "finalise SESSION/TAKE.partial from its journal");
  std::string video, trigger;
  app.add_option("--video", video, "the reference video recorded beside the take (copied in)");
  std::string usb_timecode, usb_pedal;
  app.add_option("--timecode", usb_timecode,
                 "usb-midi[:VID:PID]: MIDI Time Code from a USB-MIDI device (Tentacle Sync E, a "
                 "class-compliant interface) gives the take's timecode");
  app.add_option("--pedal", usb_pedal,
                 "usb-hid[:VID:PID]: a USB footswitch (boot keyboard); each press is a mark");
  app.add_option("--trigger", trigger,
                 "vicon[:PORT][@HOST[,HOST]]: start at a Vicon CaptureStart broadcast (UDP, port "
                 "30 by default; the take is named after it unless --take is given) and stop at "
                 "its CaptureStop, believing only the hosts given (default: loopback)");
  AddNegatedFlag(app, "--no-status", o.status, "no live status line");

  return cli.Run(argc, argv, [&] {
    if (!recover.empty()) {
      const auto s = capture::Recover(recover, video);
      std::string r = recover;
      while (!r.empty() && r.back() == '/') r.pop_back();
      Report(s, r.substr(0, r.size() - 8));
      return;
    }
    if (source_uri.empty() || session.empty() || (take.empty() && trigger.empty()))
      throw UsageError("--source, --session and --take (or --trigger) are required (or --recover)");
    auto check_name = [](const std::string& t) {
      if (t.empty() || t.find('/') != std::string::npos || t == "." || t == "..")
        throw UsageError("--take '" + t + "': expected a folder name");
    };
    if (!take.empty()) check_name(take);
    const auto trigger_spec =
        trigger.empty() ? std::nullopt : std::optional(drivers::ParseViconTrigger(trigger));
    o.session = session;
    o.take = take;
    o.video = video;
    o.status = o.status && cli.progress().mode() != ProgressMode::kNone;
    if (!take.empty()) capture::CheckNewTake(o);
    signal(SIGINT, OnSignal);
    signal(SIGTERM, OnSignal);
    signal(SIGPIPE, SIG_IGN);
    signal(SIGXFSZ, SIG_IGN);  // a file-size limit (a full quota) fails the write, not the process
    // USB devices beside the stream: their events are placed on the frames and journalled.
    capture::ExternalEvents external;
    auto usb = capture::OpenUsbDevices(usb_timecode, usb_pedal, external);
    for (auto& r : usb) r->Start();
    if (!usb.empty()) o.external = &external;
    std::unique_ptr<drivers::CaptureBroadcastListener> listener;
    if (trigger_spec) {
      listener = std::make_unique<drivers::CaptureBroadcastListener>(trigger_spec->port,
                                                                     trigger_spec->hosts);
      o.trigger_record = [&listener] { return listener->Record(); };
    }
    auto source = drivers::OpenSource(
        source_uri, pace == "fast" ? drivers::Pace::kFast : drivers::Pace::kRealtime, reconnect_s);
    std::atomic<bool> stop{false}, by_broadcast{false}, done{false};
    std::thread watcher;
    if (listener) {
      LogInfo("waiting for a capture start broadcast on UDP port " +
              std::to_string(trigger_spec->port));
      const auto start = listener->Next(g_stop);
      if (!start) throw Error("interrupted before a capture start broadcast arrived");
      if (!start->start) throw Error("a capture stop broadcast arrived before any start");
      if (take.empty()) take = start->name;
      check_name(take);
      o.take = take;
      capture::CheckNewTake(o);
      LogInfo("capture start broadcast: " + start->name);
      o.stopped_by_broadcast = &by_broadcast;
      watcher = std::thread([&, name = start->name] {
        while (!done && !g_stop) {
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
        if (g_stop) stop = true;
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
    const auto s = capture::Capture(*source, o, stop);
    for (auto& r : usb) r->Stop();
    const std::string folder = (std::filesystem::path(session) / take).string();
    Report(s, folder);
    if (s.stopped_by.rfind("error", 0) == 0)
      throw Error(s.stopped_by.substr(7) + " (the " + std::to_string(s.frames) +
                  " frames before it are kept in " + folder + ")");
  });
}
