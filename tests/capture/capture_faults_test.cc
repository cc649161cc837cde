// Fault tests of facemo-capture, with real peers over loopback: kill -9 at random
// points of a take, repeated, then --recover (never more than a second lost, the rest
// bit-identical); peers that stall, disconnect for good, send garbage, or flood.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <mutex>
#include <random>
#include <thread>

#include "core/take.h"
#include "drivers/mks1.h"
#include "tests/drivers/rig.h"
#include "tests/support/testing.h"

namespace facemo::drivers {
namespace {

using facemo::testing::ScratchDir;
namespace fs = std::filesystem;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The recorded frames equal the source's first frames, value for value.
void ExpectPrefixOfSource(const Take& got, const Take& source) {
  ASSERT_LE(got.markers.frame_count, source.markers.frame_count);
  ASSERT_EQ(got.markers.labels, source.markers.labels);
  for (int64_t f = 0; f < got.markers.frame_count; ++f)
    for (int m = 0; m < got.markers.marker_count(); ++m) {
      const size_t s = source.markers.sample_index(f, m);
      ASSERT_EQ(SampleHasPosition(got.markers.flags[s]),
                SampleHasPosition(source.markers.flags[s]));
      if (SampleHasPosition(source.markers.flags[s])) {
        ASSERT_EQ(got.markers.position(f, m), source.markers.position(f, m)) << f << " " << m;
      }
    }
}

pid_t StartCapture(const std::string& uri, const fs::path& session, const std::string& take,
                   const std::string& pace = "realtime") {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string s = session.string();
    if (!freopen("/dev/null", "w", stdout)) _exit(127);
    execl((kBin + "/facemo-capture").c_str(), "facemo-capture", "--source", uri.c_str(),
          "--session", s.c_str(), "--take", take.c_str(), "--pace", pace.c_str(), "-q",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

TEST(CaptureFaults, KillNineAtRandomPointsThenRecoverLosesLessThanASecond) {
  const Take source = ReadTakeFolder(kTake);
  const double take_s = source.markers.frame_count / source.markers.rate_hz;
  std::mt19937 rng(20261215);
  int recovered = 0, finished = 0;
  // Realtime rounds are killed anywhere in the take or just after it (while it finalises);
  // replay rounds (as fast as the disk goes: the whole capture takes about 0.08 s) anywhere in
  // the receiving or the finalisation.
  for (int round = 0; round < 8; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    ScratchDir dir;
    const bool realtime = round < 5;
    const double kill_at = realtime
                               ? std::uniform_real_distribution<double>(0.05, take_s + 0.4)(rng)
                               : std::uniform_real_distribution<double>(0.0, 0.08)(rng);
    const fs::path session = dir / "s";
    std::unique_ptr<Rig> rig;
    std::string uri = "replay:" + kTake.string();
    if (realtime) {
      rig = std::make_unique<Rig>(std::vector<std::string>{"--pace", "realtime"}, dir.path());
      uri = rig->uri;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = StartCapture(uri, session, "t", realtime ? "realtime" : "fast");
    std::this_thread::sleep_for(std::chrono::duration<double>(kill_at));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    const double killed_after = Seconds(t0);
    if (fs::exists(session / "t")) {
      // It had finished: the take is whole, and no partial folder is left.
      ++finished;
      EXPECT_FALSE(fs::exists(session / "t.partial"));
      const Take got = ReadTakeFolder(session / "t");
      EXPECT_EQ(got.markers.frame_count, source.markers.frame_count);
      ExpectPrefixOfSource(got, source);
      continue;
    }
    if (!fs::exists(session / "t.partial/journal.mks")) {
      // Killed before the journal was created: nothing had been received.
      EXPECT_LT(killed_after, 0.5) << "no journal after " << killed_after << " s";
      continue;
    }
    const auto r = facemo::testing::RunFacemo(
        "capture", {"--recover", (session / "t.partial").string(), "-q"});
    if (r.exit_code != 0) {
      // Only a journal with no frame yet cannot be made a take, and that is said.
      EXPECT_NE(r.err.find("no frames"), std::string::npos) << r.err;
      EXPECT_LT(killed_after, 1.0 + 0.3) << r.err;
      continue;
    }
    ++recovered;
    const Take got = ReadTakeFolder(session / "t");
    ExpectPrefixOfSource(got, source);
    for (const auto& e : fs::directory_iterator(session / "t"))
      EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
    EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"], "recovered from the journal");
    if (realtime) {
      // The rig sent 120 frames a second from about when capture connected (0.3 s allowed for
      // the start of facemo-capture).
      const double recorded = got.markers.frame_count / got.markers.rate_hz;
      const double sent = std::min(take_s, killed_after);
      EXPECT_GT(recorded, sent - 1.0 - 0.3)
          << "lost more than a second (killed at " << kill_at << " s)";
    }
  }
  EXPECT_GT(recovered, 2);  // the rounds did exercise recovery
  std::printf("kill -9 rounds: %d recovered, %d had finished\n", recovered, finished);
}

TEST(CaptureFaults, AStalledRigIsWaitedForAndNoted) {
  ScratchDir dir;
  Rig rig({"--pace", "realtime", "--stall-at", "120", "--stall-ms", "2000"}, dir.path());
  const auto r = facemo::testing::RunFacemo(
      "capture", {"--source", rig.uri, "--session", (dir / "s").string(), "--take", "t", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("sent no frame for"), std::string::npos) << r.err;
  const Take source = ReadTakeFolder(kTake);
  const Take got = ReadTakeFolder(dir / "s/t");
  EXPECT_EQ(got.markers.frame_count, source.markers.frame_count);
  ExpectPrefixOfSource(got, source);
  const auto& cap = got.manifest.extra["capture"];
  EXPECT_TRUE(got.manifest.dropped_frames.empty());
  EXPECT_EQ(cap["source_silences"], 1);
  EXPECT_NEAR(cap["longest_silence_s"].get<double>(), 2.0, 0.3);
  EXPECT_EQ(cap["stopped_by"], "end");
  bool noted = false;
  for (const auto& n : cap["notes"])
    noted |= n.get<std::string>().find("before frame") != std::string::npos;
  EXPECT_TRUE(noted) << cap.dump();
}

// The same stall with --silence-timeout 0.5: the take ends half a second into the silence, with
// every frame that came before it, and says why.
TEST(CaptureFaults, ASilenceTimeoutEndsTheTakeWithWhatCame) {
  ScratchDir dir;
  Rig rig({"--pace", "realtime", "--stall-at", "120", "--stall-ms", "3000"}, dir.path());
  const auto t0 = std::chrono::steady_clock::now();
  const auto r =
      facemo::testing::RunFacemo("capture", {"--source", rig.uri, "--session", (dir / "s").string(),
                                             "--take", "t", "-q", "--silence-timeout", "0.5"});
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("silence timeout"), std::string::npos) << r.err;
  const Take source = ReadTakeFolder(kTake);
  const Take got = ReadTakeFolder(dir / "s/t");
  EXPECT_GE(got.markers.frame_count, 119);  // the stall starts at frame 120 (1 s at 120 Hz)
  EXPECT_LE(got.markers.frame_count, 121);
  ExpectPrefixOfSource(got, source);
  const auto& cap = got.manifest.extra["capture"];
  EXPECT_EQ(cap["stopped_by"], "silence timeout");
  EXPECT_TRUE(got.manifest.dropped_frames.empty());
  bool noted = false;
  for (const auto& n : cap["notes"])
    noted |= n.get<std::string>().find("silence timeout") != std::string::npos;
  EXPECT_TRUE(noted) << cap.dump();
  EXPECT_LT(took, 1.0 + 0.5 + 1.5);  // the take's first second, the timeout, start and finalise
  const auto bad =
      facemo::testing::RunFacemo("capture", {"--source", rig.uri, "--session", (dir / "s").string(),
                                             "--take", "u", "-q", "--silence-timeout", "-1"});
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--silence-timeout"), std::string::npos) << bad.err;
}

// A peer written here, on a free loopback port: it accepts `connections` clients in turn, sends
// each the bytes `serve` returns and closes it, then stops listening (a reconnect finds nobody).
class RawPeer {
 public:
  explicit RawPeer(std::function<std::string(int)> serve, int connections = 1) {
    fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);  // not inherited by facemo-capture
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(listen(fd_, 4), 0);
    socklen_t len = sizeof a;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this, serve, connections] {
      for (int c = 0; c < connections; ++c) {
        const int client = accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
        if (client < 0) break;
        if (c + 1 == connections) StopListening();  // before the close a client reconnects on
        const std::string bytes = serve(c);
        size_t at = 0;
        while (at < bytes.size()) {
          const ssize_t n = send(client, bytes.data() + at, bytes.size() - at, MSG_NOSIGNAL);
          if (n <= 0) break;
          at += static_cast<size_t>(n);
        }
        close(client);
      }
      StopListening();
    });
  }
  ~RawPeer() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (fd_ >= 0) shutdown(fd_, SHUT_RDWR);  // wakes a pending accept
    }
    thread_.join();
  }
  std::string uri() const { return "mks1://127.0.0.1:" + std::to_string(port_); }

 private:
  void StopListening() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

  std::mutex mutex_;
  int fd_ = -1, port_ = 0;
  std::thread thread_;
};

// HELLO, DESCRIBE and `frames` frames of `markers` markers (values from the frame and marker
// numbers, every 7th sample occluded), as a rig would send them; END when `end`.
std::string Stream(int frames, int markers, bool end, uint64_t* seq_out = nullptr) {
  std::string s = Mks1StreamHeader();
  uint64_t seq = 0;
  s += EncodeMks1(Hello{1000.0, 0, 1, "raw peer"}, seq++);
  Describe d{"subject", "take", "", "neutral", {}};
  for (int m = 0; m < markers; ++m) d.labels.push_back("M" + std::to_string(m));
  s += EncodeMks1(d, seq++);
  for (int f = 0; f < frames; ++f) {
    Frame fr;
    fr.frame_number = f;
    fr.capture_time_s = fr.send_time_s = f / 1000.0;
    fr.labelled.resize(4 * static_cast<size_t>(markers));
    for (int m = 0; m < markers; ++m) {
      const bool seen = (f + m) % 7 != 0;
      fr.labelled[4 * m + 0] = static_cast<float>(f);
      fr.labelled[4 * m + 1] = static_cast<float>(m);
      fr.labelled[4 * m + 2] = static_cast<float>(f * 0.5 + m);
      fr.labelled[4 * m + 3] = seen ? 0.1f : -1.0f;
    }
    s += EncodeMks1(fr, seq++);
  }
  if (end) s += EncodeMks1(End{frames - 1}, seq++);
  if (seq_out) *seq_out = seq;
  return s;
}

void ExpectStreamValues(const Take& got, int frames, int markers) {
  ASSERT_EQ(got.markers.frame_count, frames);
  ASSERT_EQ(got.markers.marker_count(), markers);
  for (int f = 0; f < frames; f += 97)
    for (int m = 0; m < markers; ++m) {
      const bool seen = (f + m) % 7 != 0;
      ASSERT_EQ(SampleHasPosition(got.markers.flags[got.markers.sample_index(f, m)]), seen);
      if (seen) {
        const auto p = got.markers.position(f, m);
        ASSERT_EQ(p.x(), f);
        ASSERT_EQ(p.y(), m);
        ASSERT_EQ(p.z(), static_cast<float>(f * 0.5 + m));
      }
    }
}

TEST(CaptureFaults, APeerFloodingFramesLosesNothing) {
  // 20000 frames of 100 markers (33 MB) as fast as loopback carries them: TCP's flow control
  // holds the peer back, nothing is dropped, everything is recorded.
  ScratchDir dir;
  const int frames = 20000, markers = 100;
  RawPeer peer([&](int) { return Stream(frames, markers, true); });
  const auto r = facemo::testing::RunFacemo(
      "capture", {"--source", peer.uri(), "--session", (dir / "s").string(), "--take", "t", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Take got = ReadTakeFolder(dir / "s/t");
  ExpectStreamValues(got, frames, markers);
  EXPECT_TRUE(got.manifest.dropped_frames.empty());
  EXPECT_EQ(got.manifest.extra["capture"]["lost_messages"], 0);
  EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"], "end");
}

TEST(CaptureFaults, GarbageFromAPeerIsNamedAndWhatCameBeforeIsKept) {
  std::mt19937 rng(9);
  auto noise = [&](size_t n) {
    std::string s(n, '\0');
    for (auto& c : s) c = static_cast<char>(rng());
    return s;
  };
  {
    // Not mks1 at all: refused, and no take folder is left behind.
    ScratchDir dir;
    const std::string bytes = noise(4096);
    RawPeer peer([&](int) { return bytes; });
    const auto r = facemo::testing::RunFacemo(
        "capture",
        {"--source", peer.uri(), "--session", (dir / "s").string(), "--take", "t", "-q"});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(peer.uri()), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "s/t"));
    EXPECT_FALSE(fs::exists(dir / "s/t.partial"));
  }
  for (int trial = 0; trial < 3; ++trial) {
    // 300 good frames, then noise (the CRC catches it; a noise "length" may claim up to 4 GiB).
    SCOPED_TRACE("trial " + std::to_string(trial));
    ScratchDir dir;
    const std::string bytes = Stream(300, 20, false) + noise(1 << 16);
    RawPeer peer([&](int) { return bytes; });
    const auto r = facemo::testing::RunFacemo(
        "capture",
        {"--source", peer.uri(), "--session", (dir / "s").string(), "--take", "t", "-q"});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the take so far is kept"), std::string::npos) << r.err;
    const Take got = ReadTakeFolder(dir / "s/t");
    ExpectStreamValues(got, 300, 20);
    EXPECT_NE(got.manifest.extra["capture"]["stopped_by"].get<std::string>().find("error"),
              std::string::npos);
  }
  {
    // A well-formed frame that contradicts DESCRIBE (another marker count).
    ScratchDir dir;
    uint64_t seq = 0;
    std::string bytes = Stream(50, 20, false, &seq);
    Frame bad;
    bad.frame_number = 50;
    bad.labelled.assign(4 * 21, 0.0f);
    bytes += EncodeMks1(bad, seq);
    RawPeer peer([&](int) { return bytes; });
    const auto r = facemo::testing::RunFacemo(
        "capture",
        {"--source", peer.uri(), "--session", (dir / "s").string(), "--take", "t", "-q"});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("21"), std::string::npos) << r.err;
    ExpectStreamValues(ReadTakeFolder(dir / "s/t"), 50, 20);
  }
}

TEST(CaptureFaults, APeerThatDisconnectsForGoodEndsTheTakeWithWhatArrived) {
  ScratchDir dir;
  const std::string bytes = Stream(400, 10, false);  // no END: the peer vanishes mid-take
  RawPeer peer([&](int) { return bytes; });
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = facemo::testing::RunFacemo(
      "capture", {"--source", peer.uri(), "--session", (dir / "s").string(), "--take", "t",
                  "--reconnect", "2", "-q"});
  const double took = Seconds(t0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("disconnected"), std::string::npos) << r.err;
  EXPECT_LT(took, 6.0);  // gave up after the 2 s it was told to keep trying
  const Take got = ReadTakeFolder(dir / "s/t");
  ExpectStreamValues(got, 400, 10);
  EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"], "disconnect");
  bool noted = false;
  for (const auto& n : got.manifest.extra["capture"]["notes"])
    noted |= n.get<std::string>().find("not reconnected") != std::string::npos;
  EXPECT_TRUE(noted);
}

}  // namespace
}  // namespace facemo::drivers
