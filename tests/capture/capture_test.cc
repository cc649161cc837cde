// drivers and capture: the mks1 codec (round trip in any chunking, damage named), and
// facemo-capture recording from facemo-rig over loopback — both real executables — with the
// faults a rig shows: dropped frames, a disconnect, a malformed message, kill -9 then --recover.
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
#include "tests/capture/rig.h"
#include "tests/support/testing.h"

namespace facemo::drivers {
namespace {

using facemo::testing::ScratchDir;

// Latency is measured in bench/capture; here it is only checked to be measured and sane (a
// stuck pipe or a broken clock gives seconds), with room for a machine loaded by other tests.
constexpr double kLatencySanityMs = 250.0;
namespace fs = std::filesystem;

std::vector<Message> Sample() {
  Frame f;
  f.frame_number = 42;
  f.capture_time_s = 1.5;
  f.send_time_s = 1.5001;
  f.timecode_frame = 1080000;
  f.subframe = 3;
  f.labelled = {1, 2, 3, 0.1f, 4, 5, 6, -1};
  f.unlabelled = {7, 8, 9};
  AudioChunk a;
  a.sample_rate_hz = 48000;
  a.channels = 2;
  a.first_sample = 400;
  a.samples = {1, -2, 3, -32768};
  return {Hello{120.0, 5, 4, "rig"},
          Describe{"subject", "take", "a sentence", "happy", {"A", "B"}},
          f,
          a,
          StreamEvent{2, 42, "pedal"},
          End{42}};
}

TEST(Mks1, RoundTripsInAnyChunkingAndSkipsUnknownMessages) {
  const auto messages = Sample();
  std::string stream = Mks1StreamHeader();
  for (size_t i = 0; i < messages.size(); ++i) stream += EncodeMks1(messages[i], i);
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    Mks1Decoder d("test");
    std::vector<DecodedMessage> got;
    for (size_t at = 0; at < stream.size();) {
      const size_t n = std::min(stream.size() - at, static_cast<size_t>(1 + rng() % 40));
      d.Feed(stream.data() + at, n);
      at += n;
      while (auto m = d.Next()) got.push_back(*m);
    }
    ASSERT_EQ(got.size(), messages.size());
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].sequence, i);
      EXPECT_EQ(got[i].message.index(), messages[i].index());
    }
    const auto& f = std::get<Frame>(got[2].message);
    EXPECT_EQ(f.labelled, std::get<Frame>(messages[2]).labelled);
    EXPECT_EQ(f.unlabelled, std::get<Frame>(messages[2]).unlabelled);
    EXPECT_EQ(f.timecode_frame, 1080000);
    EXPECT_EQ(std::get<AudioChunk>(got[3].message).samples,
              std::get<AudioChunk>(messages[3]).samples);
    EXPECT_EQ(std::get<Describe>(got[1].message).labels, (std::vector<std::string>{"A", "B"}));
    EXPECT_EQ(d.pending(), 0u);
  }
  // A message of an unknown type (from a newer sender) is skipped by its length.
  std::string unknown = EncodeMks1(End{1}, 0);
  unknown[4] = 99;
  const uint32_t crc = Mks1Crc(unknown.data(), unknown.size() - 4);
  std::memcpy(unknown.data() + unknown.size() - 4, &crc, 4);
  const std::string s2 = Mks1StreamHeader() + unknown + EncodeMks1(End{7}, 1);
  Mks1Decoder d("x");
  d.Feed(s2.data(), s2.size());
  const auto m = d.Next();
  ASSERT_TRUE(m);
  EXPECT_EQ(std::get<End>(m->message).last_frame_number, 7);
  EXPECT_EQ(d.skipped(), 1);
}

TEST(Mks1, DamageIsNamedAndWhatCameBeforeIsKept) {
  const auto messages = Sample();
  std::string stream = Mks1StreamHeader();
  for (size_t i = 0; i < messages.size(); ++i) stream += EncodeMks1(messages[i], i);
  const size_t third = 8 + EncodeMks1(messages[0], 0).size() + EncodeMks1(messages[1], 1).size();
  std::string bad = stream;
  bad[third + 20] ^= 0x40;  // inside the FRAME
  Mks1Decoder d("stream.mks");
  d.Feed(bad.data(), bad.size());
  ASSERT_TRUE(d.Next());
  ASSERT_TRUE(d.Next());
  try {
    d.Next();
    ADD_FAILURE() << "a damaged message was accepted";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("stream.mks"), std::string::npos) << w;
    EXPECT_NE(w.find("byte " + std::to_string(third)), std::string::npos) << w;
    EXPECT_NE(w.find("CRC"), std::string::npos) << w;
  }
  // An impossible length is refused before anything is allocated.
  std::string huge = Mks1StreamHeader() + EncodeMks1(End{1}, 0);
  huge[8 + 3] = 0x7f;
  Mks1Decoder h("huge");
  h.Feed(huge.data(), huge.size());
  EXPECT_THROW(h.Next(), Error);
  // Not mks1 at all; a truncated tail stays pending.
  Mks1Decoder n("not");
  n.Feed("RIFF1234", 8);
  EXPECT_THROW(n.Next(), Error);
  Mks1Decoder t("tail");
  t.Feed(stream.data(), stream.size() - 3);
  int count = 0;
  while (t.Next()) ++count;
  EXPECT_EQ(count, static_cast<int>(messages.size()) - 1);
  EXPECT_GT(t.pending(), 0u);
}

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

}  // namespace
}  // namespace facemo::drivers

namespace facemo::drivers {
namespace {

TEST(Qtm, DataPacketsRoundTripAndBadSizesAreNamed) {
  QtmFrame f;
  f.timestamp_us = 123456789;
  f.frame_number = 77;
  f.labelled = {1, 2, 3, 0.5f, std::numeric_limits<float>::quiet_NaN(), 0, 0, -1};
  f.unlabelled = {4, 5, 6, 0.25f};
  f.timecode = QtmTimecode{10, 0, 8, 3, 2};
  f.has_analog = true;
  f.analog = {0.5f, -0.25f, 0.125f};
  f.analog_first_sample = 4000;
  const std::string packet = EncodeQtmData(f);
  QtmReader r("test");
  r.Feed(packet.data(), packet.size());
  const auto p = r.Next();
  ASSERT_TRUE(p);
  EXPECT_EQ(p->type, kQtmData);
  const QtmFrame g = DecodeQtmData(p->body, "test");
  EXPECT_EQ(g.timestamp_us, f.timestamp_us);
  EXPECT_EQ(g.frame_number, 77u);
  ASSERT_EQ(g.labelled.size(), 8u);
  EXPECT_EQ(g.labelled[2], 3.0f);
  EXPECT_TRUE(std::isnan(g.labelled[4]));
  EXPECT_EQ(g.unlabelled, f.unlabelled);
  ASSERT_TRUE(g.timecode);
  EXPECT_EQ(g.timecode->hours, 10);
  EXPECT_EQ(g.timecode->seconds, 8);
  EXPECT_EQ(g.timecode->frames, 3);
  EXPECT_EQ(g.timecode->subframe, 2);
  EXPECT_EQ(g.analog, f.analog);
  EXPECT_EQ(g.analog_first_sample, 4000u);
  // A component size past the packet, a marker count past the component: errors, no allocation.
  std::string bad = p->body;
  const uint32_t huge = 0x7fffffff;
  std::memcpy(&bad[16], &huge, 4);
  EXPECT_THROW(DecodeQtmData(bad, "bad"), Error);
  bad = p->body;
  std::memcpy(&bad[24], &huge, 4);
  EXPECT_THROW(DecodeQtmData(bad, "bad"), Error);
  std::string tiny = EncodeQtmPacket(kQtmData, "");
  const uint32_t four = 4;
  std::memcpy(&tiny[0], &four, 4);
  QtmReader t("tiny");
  t.Feed(tiny.data(), tiny.size());
  EXPECT_THROW(t.Next(), Error);
  // The parameters XML the rig sends reads back.
  const auto params = ParseQtmParameters(QtmParametersXml(120, {"UL", "LL"}, 48000), "xml");
  EXPECT_EQ(params.frequency_hz, 120);
  EXPECT_EQ(params.labels, (std::vector<std::string>{"UL", "LL"}));
  EXPECT_EQ(params.analog_rate_hz, 48000);
  EXPECT_THROW(ParseQtmParameters("<General></General>", "xml"), Error);
  // Numbers are parsed whole, not by atof: "120abc" and an analog rate of "48k" are named.
  std::string xml = QtmParametersXml(120, {"UL"}, 48000);
  xml.replace(xml.find("<Frequency>120"), 14, "<Frequency>120abc");
  EXPECT_THROW(ParseQtmParameters(xml, "xml"), Error);
  xml = QtmParametersXml(120, {"UL"}, 48000);
  xml.replace(xml.rfind("<Frequency>48000"), 16, "<Frequency>48k");
  try {
    ParseQtmParameters(xml, "xml");
    FAIL() << "an analog rate of 48k accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("Analog/Device/Frequency"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OpenSource("qtm://127.0.0.1:22x", Pace::kFast, 1), UsageError);
}

// A QTM RT client as Qualisys' C++ SDK behaves (commands and the answers it checks), on loopback.
class QtmTestClient {
 public:
  explicit QtmTestClient(const std::string& uri) : reader_("rig") {
    const auto colon = uri.rfind(':');
    fd_ = TcpConnect("127.0.0.1", std::stoi(uri.substr(colon + 1)));
  }
  ~QtmTestClient() {
    if (fd_ >= 0) close(fd_);
  }
  bool Send(const std::string& command) {
    return SendAll(fd_, EncodeQtmPacket(kQtmCommand, QtmString(command)));
  }
  bool SendRaw(const std::string& bytes) { return SendAll(fd_, bytes); }
  // The next packet within timeout_ms; nullopt when none came (or the rig closed: closed_).
  std::optional<QtmPacket> Next(int timeout_ms = 2000) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
      if (auto p = reader_.Next()) return p;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            until - std::chrono::steady_clock::now())
                            .count();
      pollfd p{fd_, POLLIN, 0};
      if (left <= 0 || poll(&p, 1, static_cast<int>(left)) <= 0) return std::nullopt;
      char buf[65536];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        closed_ = true;
        return std::nullopt;
      }
      reader_.Feed(buf, static_cast<size_t>(n));
    }
  }
  // A command and its answer's text (command, error or XML packet), "" when none came.
  std::pair<uint32_t, std::string> Ask(const std::string& command) {
    Send(command);
    const auto p = Next();
    if (!p) return {99, ""};
    return {p->type, p->body.substr(0, p->body.find('\0'))};
  }
  bool closed() const { return closed_; }

 private:
  int fd_ = -1;
  QtmReader reader_;
  bool closed_ = false;
};

// What the SDK's Connect, GetState, TakeControl, GetParameters, GetCurrentFrame, StreamFrames
// with a rate and components, and StreamFrames Stop expect, for two clients at once; a third
// client's malformed packet closes that client only.
TEST(Qtm, TheRigAnswersAsQtmDoesToSeveralClients) {
  ScratchDir dir;
  Rig rig({"--protocol", "qtm", "--pace", "realtime"}, dir.path(), /*once=*/false);
  ASSERT_EQ(rig.uri.rfind("qtm://", 0), 0u) << rig.uri;
  QtmTestClient a(rig.uri), b(rig.uri);
  for (QtmTestClient* c : {&a, &b}) {  // both greeted at once, neither waits for the other
    const auto hello = c->Next(1000);
    ASSERT_TRUE(hello);
    EXPECT_EQ(hello->body.substr(0, hello->body.find('\0')), "QTM RT Interface connected");
  }
  // Version negotiation as the SDK does it: high to low until one is set.
  EXPECT_EQ(a.Ask("Version 1.28"),
            std::make_pair(uint32_t{kQtmError}, std::string("Version NOT supported")));
  EXPECT_EQ(a.Ask("Version 2.0").first, kQtmError);
  EXPECT_EQ(a.Ask("Version abc").first, kQtmError);
  EXPECT_EQ(a.Ask("Version 1.99").first, kQtmError);
  EXPECT_EQ(a.Ask("Version 1.25"),
            std::make_pair(uint32_t{kQtmCommand}, std::string("Version set to 1.25")));
  EXPECT_EQ(b.Ask("Version 1.24").second, "Version set to 1.24");
  // GetState: an event packet, answered at once (the SDK's Connect waits for it).
  const auto state = a.Ask("GetState");
  EXPECT_EQ(state.first, kQtmEvent);
  EXPECT_EQ(a.Ask("TakeControl").second, "You are now master");
  EXPECT_EQ(a.Ask("TakeControl").second, "You are already master");
  EXPECT_EQ(a.Ask("ReleaseControl").second, "You are now a regular client");
  EXPECT_EQ(a.Ask("GetParameters Bogus").first, kQtmError);
  const auto xml = a.Ask("GetParameters General 3D");
  EXPECT_EQ(xml.first, kQtmXml);
  EXPECT_NE(xml.second.find("<The_3D>"), std::string::npos) << xml.second.substr(0, 200);
  // Every element the SDK's ReadGeneralSettings and Read3DSettings require (they fail on the
  // first one missing), and only the sections asked for.
  const auto general = a.Ask("GetParameters General").second;
  for (const char* e : {"Frequency",
                        "Capture_Time",
                        "Start_On_External_Trigger",
                        "Start_On_Trigger_NO",
                        "Start_On_Trigger_NC",
                        "Start_On_Trigger_Software",
                        "External_Time_Base",
                        "Enabled",
                        "Signal_Source",
                        "Signal_Mode",
                        "Frequency_Multiplier",
                        "Frequency_Divisor",
                        "Frequency_Tolerance",
                        "Nominal_Frequency",
                        "Signal_Edge",
                        "Signal_Shutter_Delay",
                        "Non_Periodic_Timeout",
                        "Processing_Actions",
                        "RealTime_Processing_Actions",
                        "Reprocessing_Actions",
                        "PreProcessing2D",
                        "Tracking",
                        "TwinSystemMerge",
                        "SplineFill",
                        "AIM",
                        "Track6DOF",
                        "ForceData",
                        "GazeVector",
                        "ExportTSV",
                        "ExportC3D",
                        "ExportMatlabFile",
                        "ExportAviFile"})
    EXPECT_NE(general.find(std::string("<") + e + ">"), std::string::npos) << e;
  EXPECT_EQ(general.find("<The_3D>"), std::string::npos);
  const auto three_d = a.Ask("GetParameters 3D").second;
  EXPECT_EQ(three_d.find("<General>"), std::string::npos);
  for (const char* e : {"AxisUpwards", "CalibrationTime", "Labels", "Label", "Name"})
    EXPECT_NE(three_d.find(std::string("<") + e + ">"), std::string::npos) << e;
  const Take served = ReadTakeFolder(kTake);
  EXPECT_NE(three_d.find("<Labels>" + std::to_string(served.markers.marker_count()) + "</Labels>"),
            std::string::npos);
  // GetCurrentFrame: one data packet with what was asked.
  a.Send("GetCurrentFrame 3D");
  auto current = a.Next();
  ASSERT_TRUE(current);
  ASSERT_EQ(current->type, kQtmData);
  // StreamFrames with a divisor and one component: every tenth frame, 3D only.
  a.Send("StreamFrames FrequencyDivisor:10 3D");
  auto started = a.Next();
  ASSERT_TRUE(started);
  EXPECT_EQ(started->type, kQtmEvent);
  std::vector<uint32_t> numbers;
  while (numbers.size() < 4) {
    const auto p = a.Next();
    ASSERT_TRUE(p);
    if (p->type != kQtmData) continue;
    uint32_t number = 0, components = 0, type = 0;
    std::memcpy(&number, p->body.data() + 8, 4);
    std::memcpy(&components, p->body.data() + 12, 4);
    std::memcpy(&type, p->body.data() + 20, 4);
    EXPECT_EQ(components, 1u);
    EXPECT_EQ(type, kQtm3d);
    numbers.push_back(number);
  }
  for (size_t i = 1; i < numbers.size(); ++i) EXPECT_EQ(numbers[i] - numbers[i - 1], 10u);
  // StreamFrames Stop mid-stream: no answer, and the frames stop.
  a.Send("StreamFrames Stop");
  while (a.Next(300)) {
  }
  EXPECT_FALSE(a.Next(500)) << "frames after StreamFrames Stop";
  EXPECT_FALSE(a.closed());
  // A third client sends a packet that declares 4 bytes: it is closed, the others go on.
  {
    QtmTestClient c(rig.uri);
    ASSERT_TRUE(c.Next(1000));
    std::string bad(8, '\0');
    bad[0] = 4;
    c.SendRaw(bad);
    while (c.Next(1000)) {
    }
    EXPECT_TRUE(c.closed());
  }
  EXPECT_EQ(b.Ask("GetState").first, kQtmEvent);
  EXPECT_EQ(a.Ask("QTMVersion").second, "QTM Version is facemo-rig (simulator)");
  EXPECT_EQ(b.Ask("StreamFrames AllFrames UDP:4545 3D").first, kQtmError);
  EXPECT_EQ(b.Ask("StreamFrames AllFrames Skeleton").first, kQtmError);
}

TEST(Qtm, CaptureFromTheRigOverTheQtmProtocol) {
  ScratchDir dir;
  Rig rig({"--protocol", "qtm", "--pace", "realtime", "--drop-every", "100"}, dir.path());
  ASSERT_EQ(rig.uri.rfind("qtm://", 0), 0u) << rig.uri;
  const auto r = facemo::testing::RunFacemo(
      "capture", {"--source", rig.uri, "--session", (dir / "s").string(), "--take", "q", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Take source = ReadTakeFolder(kTake), got = ReadTakeFolder(dir / "s/q");
  EXPECT_EQ(got.manifest.dropped_frames, (std::vector<int64_t>{100, 200, 300}));
  EXPECT_EQ(got.markers.labels, source.markers.labels);
  EXPECT_NEAR(got.markers.rate_hz, 120.0, 1e-9);
  for (int64_t f = 0; f < got.markers.frame_count; f += 7) {
    if (f + 1 == 100 || f + 1 == 200 || f + 1 == 300) continue;
    for (int m = 0; m < got.markers.marker_count(); ++m) {
      const size_t s = got.markers.sample_index(f, m);
      ASSERT_EQ(SampleHasPosition(got.markers.flags[s]),
                SampleHasPosition(source.markers.flags[s]));
      if (SampleHasPosition(source.markers.flags[s])) {
        EXPECT_EQ(got.markers.position(f, m), source.markers.position(f, m));
      }
    }
  }
  // The audio came as the analog component: bit for bit where frames were not dropped.
  ASSERT_TRUE(got.audio);
  EXPECT_EQ(got.audio->frame_count(), source.audio->frame_count());
  EXPECT_EQ(got.audio->samples[1000], source.audio->samples[1000]);
  EXPECT_EQ(got.manifest.timecode->ToString(), source.manifest.timecode->ToString());
  EXPECT_EQ(got.manifest.extra["capture"]["stopped_by"], "end");
  EXPECT_GE(got.manifest.extra["capture"]["latency_p50_ms"].get<double>(), 0.0);
  EXPECT_LT(got.manifest.extra["capture"]["latency_p99_ms"].get<double>(), kLatencySanityMs);
  // A malformed data packet: named, the take so far kept.
  Rig bad({"--protocol", "qtm", "--pace", "fast", "--malformed-at", "50"}, dir.path());
  const auto r2 = facemo::testing::RunFacemo(
      "capture", {"--source", bad.uri, "--session", (dir / "s").string(), "--take", "q2", "-q"});
  EXPECT_EQ(r2.exit_code, 1);
  EXPECT_NE(r2.err.find("component"), std::string::npos) << r2.err;
  EXPECT_EQ(ReadTakeFolder(dir / "s/q2").markers.frame_count, 50);
}

}  // namespace
}  // namespace facemo::drivers

namespace facemo::drivers {
namespace {

TEST(ViconBroadcast, EncodesDecodesAndIgnoresStrayPackets) {
  CaptureBroadcast b;
  b.name = "Take \"01\" & <more>";
  b.notes = "n";
  b.delay_ms = 40;
  b.packet_id = 7;
  const auto d = DecodeCaptureBroadcast(EncodeCaptureBroadcast(b), "test");
  EXPECT_TRUE(d.start);
  EXPECT_EQ(d.name, b.name);
  EXPECT_EQ(d.delay_ms, 40);
  EXPECT_EQ(d.packet_id, 7);
  b.start = false;
  b.result = "CANCEL";
  const auto s = DecodeCaptureBroadcast(EncodeCaptureBroadcast(b), "test");
  EXPECT_FALSE(s.start);
  EXPECT_EQ(s.result, "CANCEL");
  // What Shogun sends (a hand-written datagram in its layout).
  const auto v = DecodeCaptureBroadcast(
      "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\" ?><CaptureStart><Name "
      "VALUE=\"ROM_01\"/><Notes VALUE=\"\"/><Description VALUE=\"\"/><DatabasePath "
      "VALUE=\"D:/Shogun/Session 1\"/><Delay VALUE=\"0\"/><PacketID VALUE=\"12\"/></CaptureStart>",
      "shogun");
  EXPECT_EQ(v.name, "ROM_01");
  EXPECT_EQ(v.database_path, "D:/Shogun/Session 1");
  EXPECT_THROW(DecodeCaptureBroadcast("<Something/>", "stray"), Error);
  EXPECT_THROW(DecodeCaptureBroadcast(
                   "<CaptureStart><Name VALUE=\"t\"/><Delay VALUE=\"4O\"/></CaptureStart>", "typo"),
               Error);
  // Over UDP on loopback, a stray datagram first.
  CaptureBroadcastListener listener(0);
  std::atomic<bool> stop{false};
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(listener.port()));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  sendto(fd, "junk", 4, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  close(fd);
  b.start = true;
  b.name = "t";
  SendCaptureBroadcast("127.0.0.1", listener.port(), b);
  const auto got = listener.Next(stop, 2.0);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->name, "t");
}

// One capture broadcast sent from a given local address (127.0.0.2 is another host of loopback).
void SendFrom(const std::string& from, int port, const CaptureBroadcast& b) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in src{};
  src.sin_family = AF_INET;
  inet_pton(AF_INET, from.c_str(), &src.sin_addr);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src), 0) << std::strerror(errno);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &dst.sin_addr);
  const std::string d = EncodeCaptureBroadcast(b);
  sendto(fd, d.data(), d.size(), 0, reinterpret_cast<sockaddr*>(&dst), sizeof dst);
  close(fd);
}

// Anything on a studio network can send a capture broadcast: only the hosts given (loopback by
// default) start or stop a take; the others are refused, warned about once, and counted.
TEST(ViconBroadcast, OnlyAcceptedHostsAreBelieved) {
  EXPECT_EQ(ParseViconTrigger("vicon").port, 30);
  EXPECT_TRUE(ParseViconTrigger("vicon").hosts.empty());
  const auto t = ParseViconTrigger("vicon:3030@10.0.0.5,shogun.local");
  EXPECT_EQ(t.port, 3030);
  EXPECT_EQ(t.hosts, (std::vector<std::string>{"10.0.0.5", "shogun.local"}));
  for (const char* bad : {"vicon:0", "vicon:x", "vicon@", "vicon:30@a,,b", "vicom", "vicon:1.5"})
    EXPECT_THROW(ParseViconTrigger(bad), UsageError) << bad;
  EXPECT_THROW(CaptureBroadcastListener(0, {"no-such-host.invalid"}), Error);
  CaptureBroadcastListener listener(0, {"127.0.0.2"});
  CaptureBroadcast b;
  b.start = true;
  b.name = "t";
  std::atomic<bool> stop{false};
  SendCaptureBroadcast("127.0.0.1", listener.port(), b);  // from 127.0.0.1: refused
  SendCaptureBroadcast("127.0.0.1", listener.port(), b);
  EXPECT_FALSE(listener.Next(stop, 0.5));
  SendFrom("127.0.0.2", listener.port(), b);
  const auto got = listener.Next(stop, 2.0);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->name, "t");
  const nlohmann::json r = listener.Record();
  EXPECT_EQ(r["refused_datagrams"], 2);
  EXPECT_EQ(r["refused_from"], nlohmann::json({"127.0.0.1"}));
  EXPECT_EQ(r["accept_from"], nlohmann::json({"127.0.0.2"}));
}

TEST(ViconBroadcast, CaptureStartsAndStopsOnTheRigsBroadcast) {
  ScratchDir dir;
  const int port = 20000 + static_cast<int>(getpid() % 20000);
  // capture waits for the start notification, then names the take after it.
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string s = (dir / "s").string(),
                      trig = "vicon:" + std::to_string(port) + "@127.0.0.1";
    // The rig is started below; capture retries its connection meanwhile.
    std::string uri;
    for (int i = 0; i < 250 && uri.empty(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::ifstream in(dir / "rig.out");
      std::getline(in, uri);
    }
    execl((kBin + "/facemo-capture").c_str(), "facemo-capture", "--source", uri.c_str(),
          "--session", s.c_str(), "--trigger", trig.c_str(), "-q", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Another host of the network keeps sending a stop for the take: it must not be believed.
  std::atomic<bool> done{false};
  std::thread stray([&] {
    CaptureBroadcast stop;
    stop.start = false;
    stop.name = "s026_happy";
    while (!done) {
      SendFrom("127.0.0.2", port, stop);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  Rig rig({"--pace", "realtime", "--broadcast", "127.0.0.1:" + std::to_string(port)}, dir.path());
  int status = 0;
  waitpid(pid, &status, 0);
  done = true;
  stray.join();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const Take got = ReadTakeFolder(dir / "s/s026_happy");
  EXPECT_GT(got.markers.frame_count, 300);
  const auto& trigger = got.manifest.extra["capture"]["trigger"];
  EXPECT_GT(trigger["refused_datagrams"].get<int>(), 0) << trigger.dump();
  EXPECT_EQ(trigger["refused_from"], nlohmann::json({"127.0.0.2"})) << trigger.dump();
  EXPECT_EQ(trigger["accept_from"], nlohmann::json({"127.0.0.1"})) << trigger.dump();
}

}  // namespace
}  // namespace facemo::drivers

namespace facemo::drivers {
namespace {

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
