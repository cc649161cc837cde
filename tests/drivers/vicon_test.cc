// drivers/vicon_broadcast: Vicon's capture broadcast encodes and decodes, only accepted hosts
// are believed, and facemo-capture starts and stops on the rig's broadcast.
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
