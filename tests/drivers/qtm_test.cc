// drivers/qtm: the Qualisys RT protocol: data packets round-trip and bad sizes are named;
// facemo-rig answers as QTM does to several clients; facemo-capture records from it.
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
namespace fs = std::filesystem;

// Latency is measured in bench/capture; here it is only checked to be measured and sane (a
// stuck pipe or a broken clock gives seconds), with room for a machine loaded by other tests.
constexpr double kLatencySanityMs = 250.0;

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
