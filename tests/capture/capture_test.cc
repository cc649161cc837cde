// capture: facemo-capture recording from facemo-rig over loopback — both real executables — with
// the faults a rig shows: dropped frames, a disconnect, a malformed message, kill -9 then
// --recover.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/take.h"
#include "drivers/mks1.h"
#include "drivers/qtm.h"
#include "drivers/sources.h"
#include "drivers/vicon_broadcast.h"
#include "tests/drivers/rig.h"
#include "tests/support/testing.h"

namespace facemo::drivers {
namespace {

using facemo::testing::ScratchDir;

// Latency is measured in bench/capture; here it is only checked to be measured and sane (a
// stuck pipe or a broken clock gives seconds), with room for a machine loaded by other tests.
constexpr double kLatencySanityMs = 250.0;
namespace fs = std::filesystem;

// Everything of the source in the recording: every frame, every marker value and occlusion,
// the audio samples, the events.
void ExpectSameTake(const Take& source, const Take& got) {
  ASSERT_EQ(got.markers.frame_count, source.markers.frame_count);
  ASSERT_EQ(got.markers.labels, source.markers.labels);
  EXPECT_EQ(got.markers.first_frame, source.markers.first_frame);
  EXPECT_EQ(got.markers.rate_hz, source.markers.rate_hz);
  for (int64_t f = 0; f < source.markers.frame_count; ++f) {
    for (int m = 0; m < source.markers.marker_count(); ++m) {
      const size_t s = source.markers.sample_index(f, m);
      const bool has = SampleHasPosition(source.markers.flags[s]);
      ASSERT_EQ(SampleHasPosition(got.markers.flags[s]), has) << f << " " << m;
      if (has) {
        ASSERT_EQ(got.markers.position(f, m), source.markers.position(f, m)) << f << " " << m;
      }
    }
  }
  ASSERT_TRUE(got.audio && source.audio);
  EXPECT_EQ(got.audio->sample_rate_hz, source.audio->sample_rate_hz);
  EXPECT_EQ(got.audio->samples, source.audio->samples);
  std::vector<std::pair<std::string, double>> a, b;
  for (const auto& e : source.manifest.events) a.emplace_back(EventKindName(e.kind), e.time_s);
  for (const auto& e : got.manifest.events) b.emplace_back(EventKindName(e.kind), e.time_s);
  EXPECT_EQ(a.size(), b.size());
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    EXPECT_EQ(a[i].first, b[i].first);
    EXPECT_NEAR(a[i].second, b[i].second, 0.5 / source.markers.rate_hz);
  }
  EXPECT_EQ(got.manifest.timecode, source.manifest.timecode);
  if (source.manifest.timecode) {
    // The timecode is in take.wav too: the same BWF time reference as the source's.
    ASSERT_TRUE(got.audio->bext && source.audio->bext);
    EXPECT_EQ(got.audio->bext->time_reference, source.audio->bext->time_reference);
  }
  EXPECT_TRUE(got.manifest.dropped_frames.empty());
}

TEST(Capture, EndToEndTheRecordingEqualsTheSourceOverMks1AndQtm) {
  ScratchDir dir;
  const Take source = ReadTakeFolder(kTake);
  for (const char* protocol : {"mks1", "qtm"}) {
    Rig rig({"--protocol", protocol, "--pace", "fast"}, dir.path());
    const auto r = facemo::testing::RunFacemo(
        "capture",
        {"--source", rig.uri, "--session", (dir / "s").string(), "--take", protocol, "-q"});
    ASSERT_EQ(r.exit_code, 0) << protocol << ": " << r.err;
    SCOPED_TRACE(protocol);
    ExpectSameTake(source, ReadTakeFolder(dir / "s" / protocol));
  }
}

TEST(Capture, RecordsWhatTheRigSentWithExactDropsOverLoopback) {
  ScratchDir dir;
  Rig rig({"--pace", "fast", "--drop-every", "50"}, dir.path());
  ASSERT_FALSE(rig.uri.empty());
  const auto r = facemo::testing::RunFacemo(
      "capture", {"--source", rig.uri, "--session", (dir / "s").string(), "--take", "t1", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Take source = ReadTakeFolder(kTake), got = ReadTakeFolder(dir / "s/t1");
  std::vector<int64_t> expected;
  for (int64_t f = 49; f < source.markers.frame_count; f += 50)
    expected.push_back(source.markers.first_frame + f);
  EXPECT_EQ(got.manifest.dropped_frames, expected);
  ASSERT_EQ(
      got.markers.frame_count,
      source.markers.frame_count -
          (expected.back() == source.markers.first_frame + source.markers.frame_count - 1 ? 1 : 0));
  EXPECT_EQ(got.markers.labels, source.markers.labels);
  int compared = 0;
  for (int64_t f = 0; f < got.markers.frame_count; ++f) {
    const bool dropped = std::count(expected.begin(), expected.end(), got.markers.first_frame + f);
    for (int m = 0; m < got.markers.marker_count(); ++m) {
      const size_t s = got.markers.sample_index(f, m);
      if (dropped) {
        EXPECT_FALSE(SampleHasPosition(got.markers.flags[s]));
        continue;
      }
      ASSERT_EQ(SampleHasPosition(got.markers.flags[s]),
                SampleHasPosition(source.markers.flags[s]));
      if (SampleHasPosition(source.markers.flags[s])) {
        EXPECT_EQ(got.markers.position(f, m), source.markers.position(f, m));
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 10000);
  ASSERT_TRUE(got.audio && source.audio);
  EXPECT_EQ(got.audio->samples, source.audio->samples);  // 16-bit audio, bit for bit
  EXPECT_EQ(got.manifest.sentence, source.manifest.sentence);
  EXPECT_EQ(got.manifest.timecode, source.manifest.timecode);
  EXPECT_EQ(got.manifest.extra["capture"]["lost_messages"], expected.size());
  EXPECT_EQ(got.attachments.at("journal"), "journal.mks");
  // Nothing is overwritten.
  const auto again =
      facemo::testing::RunFacemo("capture", {"--source", "replay:" + kTake.string(), "--session",
                                             (dir / "s").string(), "--take", "t1", "-q"});
  EXPECT_EQ(again.exit_code, 1);  // not a usage error: the command line was right
  EXPECT_NE(again.err.find("exists"), std::string::npos) << again.err;
  EXPECT_EQ(again.err.find("--help"), std::string::npos) << again.err;
}

TEST(Capture, SurvivesADisconnectAndRejectsAMalformedMessage) {
  ScratchDir dir;
  {
    Rig rig({"--pace", "realtime", "--disconnect-at", "100"}, dir.path());
    const auto r = facemo::testing::RunFacemo(
        "capture", {"--source", rig.uri, "--session", (dir / "s").string(), "--take", "t1", "-q"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const Take got = ReadTakeFolder(dir / "s/t1");
    EXPECT_EQ(got.manifest.extra["capture"]["reconnects"], 1);
    EXPECT_FALSE(got.manifest.dropped_frames.empty());
    EXPECT_EQ(got.manifest.dropped_frames.front(), got.markers.first_frame + 100);
    EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"], "end");
    EXPECT_LT(got.manifest.extra["capture"]["latency_p99_ms"].get<double>(), kLatencySanityMs);
  }
  {
    Rig rig({"--pace", "fast", "--malformed-at", "200"}, dir.path());
    const auto r = facemo::testing::RunFacemo(
        "capture", {"--source", rig.uri, "--session", (dir / "s").string(), "--take", "t2", "-q"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("CRC mismatch"), std::string::npos) << r.err;
    const Take got = ReadTakeFolder(dir / "s/t2");  // the frames before it are kept
    EXPECT_EQ(got.markers.frame_count, 200);
  }
}

TEST(Capture, KillNineThenRecoverLosesLessThanASecond) {
  ScratchDir dir;
  Rig rig({"--pace", "realtime"}, dir.path());
  const fs::path session = dir / "s";
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string s = session.string();
    execl((kBin + "/facemo-capture").c_str(), "facemo-capture", "--source", rig.uri.c_str(),
          "--session", s.c_str(), "--take", "t1", "-q", static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(1800));
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  const double killed_after =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(fs::exists(session / "t1.partial/journal.mks"));
  ASSERT_FALSE(fs::exists(session / "t1"));
  // A second capture into the same take is refused until it is recovered.
  auto r = facemo::testing::RunFacemo(
      "capture", {"--source", rig.uri, "--session", session.string(), "--take", "t1", "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--recover"), std::string::npos) << r.err;
  // The take is named as the technician asked for it (its .partial folder works too: the fault
  // tests recover that way).
  r = facemo::testing::RunFacemo("capture", {"--recover", (session / "t1").string(), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find((session / "t1").string()), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(session / "t1.partial"));
  // Nothing left to recover: said, naming what was looked for.
  r = facemo::testing::RunFacemo("capture", {"--recover", (session / "t1").string(), "-q"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("t1.partial"), std::string::npos) << r.err;
  const Take got = ReadTakeFolder(session / "t1");
  // The rig sent 120 frames a second from about when capture connected.
  const double recorded = got.markers.frame_count / got.markers.rate_hz;
  EXPECT_GT(recorded, killed_after - 1.0 - 0.3) << "lost more than a second";
  EXPECT_LE(recorded, killed_after + 0.05);
  const Take source = ReadTakeFolder(kTake);
  for (int64_t f = 0; f < got.markers.frame_count; ++f)
    for (int m = 0; m < got.markers.marker_count(); ++m) {
      if (SampleHasPosition(source.markers.flags[source.markers.sample_index(f, m)])) {
        ASSERT_EQ(got.markers.position(f, m), source.markers.position(f, m));
      }
    }
}

// --help names every source scheme drivers::OpenSource accepts (taken from its own refusal of an
// unknown one), every device selector and both forms --recover takes.
TEST(Capture, HelpNamesEverySourceSchemeDeviceAndRecoverForm) {
  std::string refusal;
  try {
    drivers::OpenSource("bogus://x", drivers::Pace::kFast);
  } catch (const std::exception& e) {
    refusal = e.what();
  }
  const size_t at = refusal.find("expected ");
  ASSERT_NE(at, std::string::npos) << refusal;
  const auto help = facemo::testing::RunFacemo("capture", {"--help"});
  ASSERT_EQ(help.exit_code, 0) << help.err;
  std::string schemes = refusal.substr(at + 9);
  for (const char* sep : {", ", " or "}) {
    for (size_t p = schemes.find(sep); p != std::string::npos; p = schemes.find(sep))
      schemes.replace(p, std::string(sep).size(), "\n");
  }
  std::istringstream each(schemes);
  int n = 0;
  for (std::string scheme; std::getline(each, scheme); ++n)
    EXPECT_NE(help.out.find(scheme), std::string::npos) << scheme << " is not in --help:\n"
                                                        << help.out;
  EXPECT_GE(n, 3) << refusal;
  for (const char* word : {"usb-midi", "usb-hid", "vicon", "SESSION/TAKE.partial", "SESSION/TAKE"})
    EXPECT_NE(help.out.find(word), std::string::npos) << word;
}

TEST(Capture, ReplaysATakeFolderAndAnMksFile) {
  ScratchDir dir;
  auto r = facemo::testing::RunFacemo(
      "capture", {"--source", "replay:" + kTake.string(), "--pace", "fast", "--session",
                  (dir / "s").string(), "--take", "a", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = facemo::testing::RunFacemo(
      "capture", {"--source", "replay:" + (dir / "s/a/journal.mks").string(), "--pace", "fast",
                  "--session", (dir / "s").string(), "--take", "b", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Take a = ReadTakeFolder(dir / "s/a"), b = ReadTakeFolder(dir / "s/b");
  EXPECT_EQ(a.markers.positions_mm, b.markers.positions_mm);
  EXPECT_EQ(a.audio->samples, b.audio->samples);
  EXPECT_TRUE(a.manifest.dropped_frames.empty());
  r = facemo::testing::RunFacemo("capture",
                                 {"--source", "tcp://x", "--session", "s", "--take", "t"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("mks1://HOST:PORT"), std::string::npos) << r.err;
}

TEST(Capture, SigintFinalisesCleanly) {
  ScratchDir dir;
  Rig rig({"--pace", "realtime"}, dir.path());
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string s = (dir / "s").string();
    execl((kBin + "/facemo-capture").c_str(), "facemo-capture", "--source", rig.uri.c_str(),
          "--session", s.c_str(), "--take", "t", "-q", static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const Take got = ReadTakeFolder(dir / "s/t");
  EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"], "signal");
  EXPECT_GT(got.markers.frame_count, 80);
  EXPECT_LT(got.markers.frame_count, 200);
}

// A full disk, simulated by a file-size limit (RLIMIT_FSIZE, per file): the journal cannot grow,
// the capture stops with a message naming it, and what was written is finalised into the take.
TEST(Capture, FullDiskStopsCleanlyKeepingWhatWasWritten) {
  ScratchDir dir;
  Rig rig({"--pace", "fast"}, dir.path());
  const std::string cmd = "ulimit -f 400 && exec '" + kBin + "/facemo-capture' --source '" +
                          rig.uri + "' --session '" + (dir / "s").string() + "' --take t -q 2>'" +
                          (dir / "err").string() + "' >/dev/null";
  const int status = std::system(("sh -c \"" + cmd + "\"").c_str());
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = facemo::testing::ReadFileBytes(dir / "err");
  EXPECT_NE(err.find("journal write failed"), std::string::npos) << err;
  const Take got = ReadTakeFolder(dir / "s/t");
  EXPECT_GT(got.markers.frame_count, 50);
  EXPECT_LT(got.markers.frame_count, 351);
  EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"].get<std::string>().rfind(
                "error: journal write failed", 0),
            0u);
  // Every frame in the take is one the rig sent, unchanged.
  const Take source = ReadTakeFolder(kTake);
  for (int64_t f = 0; f < got.markers.frame_count; ++f) {
    if (SampleHasPosition(source.markers.flags[source.markers.sample_index(f, 0)])) {
      ASSERT_EQ(got.markers.position(f, 0), source.markers.position(f, 0));
    }
  }
}

}  // namespace
}  // namespace facemo::drivers
