// facemo-sync REF OTHER -o sync.json: where OTHER's audio sits in REF's time
// (docs/formats/sync-json.md).
#include <cstdio>
#include <iostream>

#include "core/cli.h"
#include "core/error.h"
#include "core/json_io.h"
#include "preprocess/sync.h"

int main(int argc, char** argv) {
  facemo::Cli cli(
      "sync",
      "Find the offset and clock drift of OTHER's audio against REF's (any media FFmpeg reads), by "
      "GCC-PHAT cross-correlation, coarse to fine.");
  facemo::preprocess::SyncOptions o;
  std::string ref, other, out;
  bool json = false, no_timecode = false, strict = false;
  auto& app = cli.app();
  app.add_option("ref", ref, "the reference (e.g. the mocap take.wav)")->required();
  app.add_option("other", other, "the file to place in REF's time (e.g. the reference video)")
      ->required();
  app.add_option("-o,--out", out, "sync.json to write");
  app.add_flag("--json", json, "also print sync.json to stdout");
  app.add_option("--rate", o.rate_hz, "analysis sample rate, Hz")->capture_default_str();
  app.add_option("--window", o.window_s, "fine-stage window, s")->capture_default_str();
  app.add_option("--max-windows", o.max_windows, "fine-stage windows at most")
      ->capture_default_str();
  app.add_option("--max-drift-ppm", o.max_drift_ppm, "largest clock drift searched for")
      ->capture_default_str();
  app.add_flag("--keep-codec-delay", o.keep_codec_delay,
               "decode without dropping encoder delay (to measure it)");
  app.add_flag("--no-timecode", no_timecode,
               "ignore time references (Broadcast WAV bext, MOV/MP4 timecode tracks) and "
               "correlate the whole of both");
  app.add_option("--near", o.near_s,
                 "search only offsets near this one, s (e.g. from a slate or a log; "
                 "time references are then not read)");
  app.add_option("--within", o.near_radius_s, "how far from --near to search, s")
      ->capture_default_str();
  app.add_flag("--strict", strict,
               "exit 1 when the offset is ambiguous (confidence below 1.5; sync.json is still "
               "written, with its candidates)");
  return cli.Run(argc, argv, [&] {
    o.use_timecode = !no_timecode;
    const auto r = facemo::preprocess::SyncFiles(ref, other, o, cli.progress());
    const nlohmann::json j = facemo::preprocess::SyncToJson(r, ref, other);
    if (!out.empty()) facemo::WriteJsonFile(out, j);
    if (json || out.empty()) std::cout << j.dump(2) << "\n";
    char line[256];
    std::snprintf(line, sizeof line,
                  "%s: offset %.6f s (%.2f samples at %d Hz), drift %+.1f ppm%s, confidence "
                  "%.1f%s",
                  r.method.c_str(), r.offset_s, r.offset_samples, r.rate_hz, r.drift_ppm,
                  r.drift_measured ? "" : " (not measured)", r.confidence,
                  r.ambiguous() ? " AMBIGUOUS: see candidates" : "");
    facemo::LogInfo(line);
    if (strict && r.ambiguous()) {
      char why[160];
      std::snprintf(why, sizeof why,
                    "%s: ambiguous offset (confidence %.2f, expected at least 1.5; --strict)",
                    other.c_str(), r.confidence);
      throw facemo::Error(why);
    }
  });
}
