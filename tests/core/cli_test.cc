// The executables as a user runs them: exit codes, messages, --help/--version, --json.
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/c3d.h"
#include "core/error.h"
#include "core/options.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::RunFacemo;
using facemo::testing::ScratchDir;

TEST(Options, ChecksNameTheFieldTheValueAndWhatWasExpected) {
  auto message = [](auto f) { return facemo::testing::ErrorMessage<UsageError>(f); };
  EXPECT_EQ(message([] { CheckRange("window_s", 0.05, 0.1, 30, "s"); }),
            "option window_s = 0.05: expected 0.1..30 s");
  EXPECT_EQ(message([] { CheckRange("count", std::nan(""), 1, 10000); }),
            "option count = nan: expected 1..10000");
  EXPECT_EQ(message([] { CheckPositive("max_rms_mm", 0, "mm"); }),
            "option max_rms_mm = 0: expected > 0 mm");
  EXPECT_EQ(message([] { CheckPositive("max_rms_mm", INFINITY); }),
            "option max_rms_mm = inf: expected > 0");
  EXPECT_EQ(message([] { CheckOption(false, "rigid_markers", "2 markers", "at least 3"); }),
            "option rigid_markers = 2 markers: expected at least 3");
  EXPECT_EQ(message([] { CheckRange("rate_hz", 48000, 4000, 192000, "Hz"); }), "no error");
}

// The benchmarks (bench/) are built into build/bench, not beside the user's tools, and each
// answers --help through the common CLI layer.
TEST(Cli, BenchmarksLiveOutsideBinAndAnswerHelp) {
#ifndef FACEMO_BENCH_DIR
  GTEST_SKIP() << "this build has no benchmarks (the sanitizer build leaves them out)";
#else
  const std::filesystem::path bench = FACEMO_BENCH_DIR;
  for (const auto& e : std::filesystem::directory_iterator(facemo::testing::BinDir()))
    EXPECT_NE(e.path().filename().string().rfind("facemo-bench-", 0), 0u) << e.path();
  for (const char* name :
       {"c3d", "sync", "clean", "align", "learn", "synth", "capture", "retarget", "render"}) {
    const auto exe = bench / (std::string("facemo-bench-") + name);
    ASSERT_TRUE(std::filesystem::exists(exe)) << exe;  // test_core depends on every benchmark
    const ProcessResult r = RunProcess(std::vector<std::string>{exe.string(), "--help"});
    EXPECT_EQ(r.exit_code, 0) << exe << ": " << r.err;
    EXPECT_NE(r.out.find("Usage:"), std::string::npos) << exe << ": " << r.out;
    const ProcessResult bad =
        RunProcess(std::vector<std::string>{exe.string(), "--no-such-option"});
    EXPECT_EQ(bad.exit_code, 2) << exe << ": " << bad.err;
  }
#endif
}

TEST(Cli, HelpVersionAndUsageErrors) {
  const auto help = RunFacemo("info", {"--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--progress"), std::string::npos);
  EXPECT_NE(help.out.find("--json"), std::string::npos);
  const auto version = RunFacemo("info", {"--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.out.find("facemo 0."), std::string::npos);
  EXPECT_EQ(RunFacemo("info", {}).exit_code, 2);
  EXPECT_EQ(RunFacemo("info", {"--no-such-flag", "x"}).exit_code, 2);
  EXPECT_EQ(RunFacemo("info", {"--progress=sideways", "x"}).exit_code, 2);
}

TEST(Cli, InfoOnEveryRealFile) {
  FACEMO_REQUIRE_SHARED(c3d_dir, "c3d");
  FACEMO_REQUIRE_SHARED(trc_dir, "trc");
  for (const auto& dir : {c3d_dir, trc_dir}) {
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().filename() == "Truncated.trc") continue;
      const auto r = RunFacemo("info", {"--json", e.path().string()});
      ASSERT_EQ(r.exit_code, 0) << e.path() << "\n" << r.err;
      const nlohmann::json j = nlohmann::json::parse(r.out);
      EXPECT_GT(j["markers"].get<int>(), 0) << e.path();
      EXPECT_GT(j["frames"].get<int>(), 0) << e.path();
      EXPECT_GT(j["rate_hz"].get<double>(), 0) << e.path();
      if (j["kind"] == "c3d") {
        EXPECT_TRUE(j.contains("analog"));
        EXPECT_TRUE(j.contains("events"));
      }
      const auto text = RunFacemo("info", {e.path().string()});
      EXPECT_EQ(text.exit_code, 0);
      EXPECT_NE(text.out.find("frames"), std::string::npos);
    }
  }
  const auto eb = RunFacemo("info", {"--json", (c3d_dir / "Eb015pi.c3d").string()});
  const nlohmann::json j = nlohmann::json::parse(eb.out);
  EXPECT_EQ(j["markers"], 26);
  EXPECT_EQ(j["analog"]["channels"], 16);
  EXPECT_EQ(j["events"].size(), 3u);
}

// Media files as FFmpeg's own ffprobe reports them (streams, codecs, sizes, rates, duration, the
// container's timecode); label files and TextGrid tiers with their intervals under -v.
TEST(Cli, InfoOnMediaAndLabelFiles) {
  const std::filesystem::path session =
      std::filesystem::path(FACEMO_SOURCE_DIR) / "fixtures/session";
  std::vector<std::filesystem::path> media = {session / "s026_happy/video.mp4"};
  if (!facemo::testing::SharedDataDir().empty()) {
    for (const char* f : {"av/creative_common.mp4", "av/test1.mp3"})
      if (std::filesystem::exists(facemo::testing::SharedData(f)))
        media.push_back(facemo::testing::SharedData(f));
  }
  for (const auto& path : media) {
    SCOPED_TRACE(path.string());
    const auto r = RunFacemo("info", {"--json", path.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["kind"], "media");
    const auto probe = RunProcess({"ffprobe", "-v", "error", "-show_entries",
                                   "format=duration:stream=index,codec_name,codec_type,width,"
                                   "height,sample_rate,channels:stream_tags=timecode",
                                   "-of", "json", path.string()});
    ASSERT_EQ(probe.exit_code, 0) << probe.err;
    const nlohmann::json p = nlohmann::json::parse(probe.out);
    EXPECT_NEAR(j["duration_s"].get<double>(),
                std::stod(p["format"]["duration"].get<std::string>()),
                1e-3);  // ffprobe prints microseconds
    ASSERT_EQ(j["streams"].size(), p["streams"].size());
    std::string timecode;
    for (size_t i = 0; i < p["streams"].size(); ++i) {
      const auto& a = j["streams"][i];
      const auto& b = p["streams"][i];
      EXPECT_EQ(a["type"], b["codec_type"]);
      if (b.contains("codec_name")) {
        EXPECT_EQ(a["codec"], b["codec_name"]);
      }
      if (b["codec_type"] == "video") {
        EXPECT_EQ(a["width"], b["width"]);
        EXPECT_EQ(a["height"], b["height"]);
      }
      if (b["codec_type"] == "audio") {
        EXPECT_EQ(a["sample_rate_hz"].get<int>(), std::stoi(b["sample_rate"].get<std::string>()));
        EXPECT_EQ(a["channels"], b["channels"]);
      }
      if (b.contains("tags") && b["tags"].contains("timecode") && timecode.empty())
        timecode = b["tags"]["timecode"];
    }
    EXPECT_EQ(j["audio"].get<bool>(), true);
    if (timecode.empty()) {
      EXPECT_FALSE(j.contains("timecode"));
    } else {
      EXPECT_EQ(j["timecode"]["label"], timecode);
    }
  }
  const auto text = RunFacemo("info", {media[0].string()});
  EXPECT_NE(text.out.find("video h264, 640 x 480, 29.970 fps"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("timecode     09:59:32:00"), std::string::npos) << text.out;

  // A face: its meshes, targets, marked vertices, skins, animations, extensions.
  {
    const auto f = RunFacemo(
        "info",
        {"--json",
         (std::filesystem::path(FACEMO_SOURCE_DIR) / "fixtures/face/default-face.glb").string()});
    ASSERT_EQ(f.exit_code, 0) << f.err;
    const nlohmann::json j = nlohmann::json::parse(f.out);
    EXPECT_EQ(j["kind"], "face");
    EXPECT_EQ(j["targets"], 16);
    ASSERT_EQ(j["meshes"].size(), 1u);
    EXPECT_EQ(j["meshes"][0]["marker_vertices"], 36);
    EXPECT_EQ(j["meshes"][0]["targets"][0], "jawOpen");
    EXPECT_EQ(j["animations"], 0);
    EXPECT_TRUE(j["extensions_required"].empty());
  }
  // A label file: counts, and the intervals as they are in the file under -v.
  ScratchDir scratch;
  const std::filesystem::path lab = scratch / "phones.lab";
  std::ofstream(lab) << "0 0.2 sil\n0.2 0.31 HH\n0.31 0.45 AH\n0.45 0.6 sil\n";
  auto r = RunFacemo("info", {"--json", lab.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["kind"], "labels");
  EXPECT_EQ(j["items"], 4);
  EXPECT_EQ(j["pauses"], 2);
  EXPECT_EQ(j["distinct_labels"], 3);
  EXPECT_EQ(j["intervals"][1][2], "HH");
  EXPECT_DOUBLE_EQ(j["intervals"][1][1].get<double>(), 0.31);
  r = RunFacemo("info", {lab.string()});
  EXPECT_EQ(r.out.find("0.310  0.450  AH"), std::string::npos) << "intervals only with -v";
  r = RunFacemo("info", {"-v", lab.string()});
  EXPECT_NE(r.out.find("    0.310  0.450  AH\n"), std::string::npos) << r.out;
  // A TextGrid's tiers with -v.
  const std::filesystem::path grid = scratch / "a.TextGrid";
  std::ofstream(grid) << "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\n"
                         "xmax = 0.6\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n"
                         "        class = \"IntervalTier\"\n        name = \"phones\"\n"
                         "        xmin = 0\n        xmax = 0.6\n        intervals: size = 2\n"
                         "        intervals [1]:\n            xmin = 0\n            xmax = 0.25\n"
                         "            text = \"M\"\n        intervals [2]:\n"
                         "            xmin = 0.25\n            xmax = 0.6\n"
                         "            text = \"AA\"\n";
  r = RunFacemo("info", {"-v", grid.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("phones (IntervalTier): 2 items\n    0.000  0.250  M\n    0.250  0.600  AA"),
            std::string::npos)
      << r.out;
}

TEST(Cli, TruncatedTrcExitsOneWithAClearMessage) {
  FACEMO_REQUIRE_SHARED(path, "trc/Truncated.trc");
  const auto r = RunFacemo("info", {path.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("Truncated.trc"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("expected"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(Cli, InfoOnATakeFolderAndJsonProgress) {
  ScratchDir scratch;
  Take t;
  t.manifest.take_id = "t1";
  t.manifest.expression = "sad";
  t.markers.labels = {"UL", "LL"};
  t.markers.rate_hz = 120.0;
  t.markers.Resize(12);
  WriteTakeFolder(scratch / "session" / "t1", t);
  const auto r =
      RunFacemo("info", {"--json", "--progress=json", (scratch / "session" / "t1").string(),
                         (scratch / "session").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["kind"], "take");
  EXPECT_EQ(j[0]["checksums"], "verified");
  EXPECT_EQ(j[0]["expression"], "sad");
  EXPECT_EQ(j[1]["kind"], "session");
  EXPECT_EQ(j[1]["takes"].size(), 1u);
  // stderr holds only JSON progress lines: begin ... end.
  std::istringstream lines(r.err);
  std::string line, first, last;
  while (std::getline(lines, line)) {
    const nlohmann::json p = nlohmann::json::parse(line);  // throws if not JSON
    EXPECT_EQ(p["stage"], "describe");
    if (first.empty()) first = p["event"];
    last = p["event"];
  }
  EXPECT_EQ(first, "begin");
  EXPECT_EQ(last, "end");
}

TEST(Cli, InfoSummarisesOurJsonFiles) {
  ScratchDir scratch;
  std::ofstream(scratch / "sync.json")
      << R"({"format": "facemo-sync", "version": 1, "offset_s": 0.25, "windows": [1, 2]})";
  const auto r = RunFacemo("info", {"--json", (scratch / "sync.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "facemo-sync");
  EXPECT_EQ(j["fields"]["offset_s"], 0.25);
  EXPECT_EQ(j["fields"]["windows"], "2 entries");
  std::ofstream(scratch / "bad.json") << "{not json";
  const auto bad = RunFacemo("info", {(scratch / "bad.json").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("bad.json: not valid JSON"), std::string::npos) << bad.err;
}

TEST(Cli, MissingAndUnknownFilesExitOne) {
  ScratchDir scratch;
  EXPECT_EQ(RunFacemo("info", {(scratch / "nothing.c3d").string()}).exit_code, 1);
  std::ofstream(scratch / "notes.txt") << "hello";
  const auto r = RunFacemo("info", {(scratch / "notes.txt").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("expected .c3d"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace facemo
