// facemo-capture: records a take from a live rig (mks1://HOST:PORT) or a replay (replay:PATH)
// crash-safely into SESSION/TAKE; --recover finalises the journal a crash left behind.
#include <signal.h>

#include <atomic>
#include <cstdio>

#include "capture/capture.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"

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
  app.add_option("--pace", pace, "replay pace: realtime | fast")->capture_default_str();
  app.add_option("--reconnect", reconnect_s, "seconds to keep reconnecting after a disconnect")
      ->capture_default_str();
  app.add_option("--sync-interval", o.sync_interval_s, "journal fsync period, s")
      ->capture_default_str();
  app.add_option("--recover", recover, "finalise SESSION/TAKE.partial from its journal");
  std::string video;
  app.add_option("--video", video, "the reference video recorded beside the take (copied in)");
  app.add_flag("!--no-status", o.status, "no live status line");

  return cli.Run(argc, argv, [&] {
    if (!recover.empty()) {
      const auto s = capture::Recover(recover, video);
      std::string r = recover;
      while (!r.empty() && r.back() == '/') r.pop_back();
      Report(s, r.substr(0, r.size() - 8));
      return;
    }
    if (source_uri.empty() || session.empty() || take.empty())
      throw UsageError("--source, --session and --take are required (or --recover)");
    if (take.find('/') != std::string::npos || take == "." || take == "..")
      throw UsageError("--take " + take + ": expected a folder name");
    if (pace != "realtime" && pace != "fast") throw UsageError("--pace: expected realtime or fast");
    o.session = session;
    o.take = take;
    o.video = video;
    o.status = o.status && cli.progress().mode() != ProgressMode::kNone;
    capture::CheckNewTake(o);
    signal(SIGINT, OnSignal);
    signal(SIGTERM, OnSignal);
    signal(SIGPIPE, SIG_IGN);
    auto source = drivers::OpenSource(
        source_uri, pace == "fast" ? drivers::Pace::kFast : drivers::Pace::kRealtime, reconnect_s);
    const auto s = capture::Capture(*source, o, g_stop);
    const std::string folder = (std::filesystem::path(session) / take).string();
    Report(s, folder);
    if (s.stopped_by.rfind("error", 0) == 0)
      throw Error(s.stopped_by.substr(7) + " (the " + std::to_string(s.frames) +
                  " frames before it are kept in " + folder + ")");
  });
}
