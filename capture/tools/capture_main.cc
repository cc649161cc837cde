// facemo-capture: records a take from a live rig (mks1://HOST:PORT, qtm://HOST[:PORT]) or a replay
// (replay:PATH) crash-safely into SESSION/TAKE; --recover finalises the journal a crash left
// behind. The stage is capture/run.h's RunCapture; this file parses flags and prints.
#include <signal.h>

#include <atomic>
#include <cstdio>

#include "capture/run.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"

using namespace facemo;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

void Report(const capture::RunCaptureSummary& r) {
  const capture::CaptureStats& s = r.stats;
  std::printf("%s\n", r.folder.string().c_str());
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
          "Record a take crash-safely from a marker source (mks1://HOST:PORT, qtm://HOST[:PORT], "
          "replay:FILE.mks, replay:TAKE_FOLDER) into SESSION/TAKE, or --recover an interrupted "
          "one.");
  capture::RunCaptureOptions o;
  std::string recover;
  auto& app = cli.app();
  app.add_option("--source", o.source,
                 "mks1://HOST:PORT | qtm://HOST[:PORT] (QTM RT, port 22223 by default) | "
                 "replay:PATH (a journal.mks or a take folder)");
  app.add_option("--session", o.session, "session folder (created if missing)");
  app.add_option("--take", o.take, "take name: the folder SESSION/TAKE");
  app.add_option("--duration", o.capture.duration_s,
                 "stop after this many seconds (0: at the take's end)")
      ->capture_default_str();
  app.add_option("--silence-timeout", o.capture.silence_timeout_s,
                 "end the take when the source sends no frame for this long, s (0: wait)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--pace", o.pace, "replay pace")
      ->check(CLI::IsMember({"realtime", "fast"}))
      ->capture_default_str();
  app.add_option("--reconnect", o.reconnect_s, "seconds to keep reconnecting after a disconnect")
      ->capture_default_str();
  app.add_option("--sync-interval", o.capture.sync_interval_s, "journal fsync period, s")
      ->capture_default_str();
  app.add_option("--recover", recover,
                 "finalise an interrupted capture: SESSION/TAKE or SESSION/TAKE.partial");
  app.add_option("--video", o.video, "the reference video recorded beside the take (copied in)");
  app.add_option("--timecode", o.usb_timecode,
                 "usb-midi[:VID:PID]: MIDI Time Code from a USB-MIDI device (Tentacle Sync E, a "
                 "class-compliant interface) gives the take's timecode");
  app.add_option("--pedal", o.usb_pedal,
                 "usb-hid[:VID:PID]: a USB footswitch (boot keyboard); each press is a mark");
  app.add_option("--trigger", o.trigger,
                 "vicon[:PORT][@HOST[,HOST]]: start at a Vicon CaptureStart broadcast (UDP, port "
                 "30 by default; the take is named after it unless --take is given) and stop at "
                 "its CaptureStop, believing only the hosts given (default: loopback)");
  AddNegatedFlag(app, "--no-status", o.capture.status, "no live status line");

  return cli.Run(argc, argv, [&] {
    if (!recover.empty()) return Report(capture::RunRecover(recover, o.video));
    o.capture.status = o.capture.status && cli.progress().mode() != ProgressMode::kNone;
    o.Check();  // before the signal handlers: a usage error exits as one
    signal(SIGINT, OnSignal);
    signal(SIGTERM, OnSignal);
    signal(SIGPIPE, SIG_IGN);
    signal(SIGXFSZ, SIG_IGN);  // a file-size limit (a full quota) fails the write, not the process
    const capture::RunCaptureSummary s = capture::RunCapture(o, g_stop);
    Report(s);
    if (!s.error.empty()) throw Error(s.error);
  });
}
