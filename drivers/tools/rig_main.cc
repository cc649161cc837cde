// facemo-rig: a rig simulator. Serves a session's recorded takes over mks1 (docs/formats/mks1.md)
// on TCP, at the recorded pace or as fast as the client reads, with faults on request: dropped
// frames, jitter, a stall, a disconnect, a malformed message.
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <thread>

#include "core/cli.h"
#include "core/error.h"
#include "core/take.h"
#include "drivers/qtm.h"
#include "drivers/sources.h"
#include "drivers/vicon_broadcast.h"

using namespace facemo;
using namespace facemo::drivers;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct Faults {
  int drop_every = 0, stall_at = -1, stall_ms = 0, malformed_at = -1;
  double jitter_ms = 0;
};

// One QTM RT client (protocol 1.25, little-endian): the greeting, commands answered until
// StreamFrames, then the take as data packets (3DRes, 3DNoLabelsRes, Timecode, Analog carrying
// the scratch audio), the "RT from file" events around it, NoMoreData at the end.
bool ServeQtm(int fd, const Take& take, bool realtime, const Faults& faults) {
  using namespace facemo::drivers;
  auto send = [&](uint32_t type, const std::string& body) {
    return SendAll(fd, EncodeQtmPacket(type, body));
  };
  if (!send(kQtmCommand, QtmString("QTM RT Interface connected"))) return false;
  const auto& m = take.markers;
  const int audio_rate = take.audio ? take.audio->sample_rate_hz : 0;
  QtmReader reader("client");
  std::string streaming;
  while (streaming.empty() && !g_stop) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    char buf[4096];
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return false;
    reader.Feed(buf, static_cast<size_t>(n));
    while (auto packet = reader.Next()) {
      const std::string c = packet->body.substr(0, packet->body.find('\0'));
      bool ok = true;
      if (c.rfind("Version ", 0) == 0) {
        ok = send(kQtmCommand, QtmString("Version set to " + c.substr(8)));
      } else if (c == "ByteOrder") {
        ok = send(kQtmCommand, QtmString("It's little endian"));
      } else if (c == "QTMVersion") {
        ok = send(kQtmCommand, QtmString("QTM Version is facemo-rig (simulator)"));
      } else if (c.rfind("GetParameters", 0) == 0) {
        ok = send(kQtmXml, QtmString(QtmParametersXml(m.rate_hz, m.labels, audio_rate)));
      } else if (c.rfind("StreamFrames", 0) == 0 && c != "StreamFrames Stop") {
        streaming = c;
      } else {
        ok = send(kQtmError, QtmString("Parse error"));
      }
      if (!ok) return false;
    }
  }
  if (g_stop) return false;
  const bool analog = streaming.find("Analog") != std::string::npos && take.audio;
  const bool timecode = streaming.find("Timecode") != std::string::npos && take.manifest.timecode;
  if (!send(kQtmEvent, std::string(1, static_cast<char>(kQtmEventRtFromFileStarted)))) return false;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> jitter(0, faults.jitter_ms / 1000.0);
  const double start = WallSeconds();
  const int64_t tc0 = timecode ? take.manifest.timecode->ToFrameNumber() : 0;
  const int sub = timecode ? take.manifest.timecode->subframes_per_frame : 1;
  int64_t audio_at = 0;
  for (int64_t f = 0; f < m.frame_count && !g_stop; ++f) {
    if (realtime) {
      const double due = start + f / m.rate_hz + jitter(rng);
      while (!g_stop && WallSeconds() < due)
        std::this_thread::sleep_for(
            std::chrono::duration<double>(std::min(0.005, due - WallSeconds())));
    }
    if (f == faults.stall_at)
      std::this_thread::sleep_for(std::chrono::milliseconds(faults.stall_ms));
    QtmFrame q;
    q.timestamp_us = static_cast<int64_t>(std::llround((start + f / m.rate_hz) * 1e6));
    q.frame_number = static_cast<uint32_t>(m.first_frame + f);
    q.labelled.resize(static_cast<size_t>(m.marker_count()) * 4);
    for (int k = 0; k < m.marker_count(); ++k) {
      float* p = &q.labelled[static_cast<size_t>(k) * 4];
      const size_t s = m.sample_index(f, k);
      if (SampleHasPosition(m.flags[s])) {
        const auto pos = m.position(f, k);
        p[0] = pos.x(), p[1] = pos.y(), p[2] = pos.z(), p[3] = std::max(m.residuals_mm[s], 0.0f);
      } else {
        p[0] = p[1] = p[2] = std::numeric_limits<float>::quiet_NaN(), p[3] = -1;
      }
    }
    if (timecode) {
      const Timecode t = Timecode::FromFrameNumber(tc0 + f / sub, take.manifest.timecode->standard);
      q.timecode = QtmTimecode{t.hours, t.minutes, t.seconds, t.frames, static_cast<int>(f % sub)};
    }
    if (analog) {
      const auto& a = *take.audio;
      const auto until = std::min<int64_t>(
          a.frame_count(),
          static_cast<int64_t>(std::llround((f + 1) * a.sample_rate_hz / m.rate_hz)));
      q.has_analog = true;
      q.analog_first_sample = static_cast<uint32_t>(audio_at);
      for (int64_t i = audio_at; i < until; ++i)
        q.analog.push_back(a.samples[static_cast<size_t>(i * a.channels)]);
      audio_at = std::max(audio_at, until);
    }
    if (faults.drop_every > 0 && f % faults.drop_every == faults.drop_every - 1) continue;
    std::string bytes = EncodeQtmData(q);
    if (f == faults.malformed_at) {
      const uint32_t bad = 0x7fffffff;  // a component size far past the packet
      std::memcpy(&bytes[8 + 16], &bad, 4);
    }
    if (!SendAll(fd, bytes)) return false;
  }
  return send(kQtmEvent, std::string(1, static_cast<char>(kQtmEventRtFromFileStopped))) &&
         send(kQtmNoMoreData, "");
}
}  // namespace

int main(int argc, char** argv) {
  Cli cli("rig",
          "Serve a session's recorded takes as a live rig would, over mks1 on TCP, with optional "
          "fault injection.");
  std::string session, take_name, host = "127.0.0.1", pace = "realtime", protocol = "mks1";
  int port = 0, drop_every = 0, stall_at = -1, stall_ms = 0, disconnect_at = -1, malformed_at = -1;
  double jitter_ms = 0;
  bool once = false;
  auto& app = cli.app();
  app.add_option("--session", session, "session folder (or one take folder)")->required();
  app.add_option("--take", take_name, "serve only this take");
  app.add_option("--host", host, "address to listen on")->capture_default_str();
  app.add_option("--port", port, "TCP port (0: any free one, printed)")->capture_default_str();
  app.add_option("--protocol", protocol,
                 "mks1 (ours, docs/formats/mks1.md) or qtm (Qualisys RT protocol 1.25, "
                 "little-endian)")
      ->check(CLI::IsMember({"mks1", "qtm"}))
      ->capture_default_str();
  app.add_option("--pace", pace, "replay pace")
      ->check(CLI::IsMember({"realtime", "fast"}))
      ->capture_default_str();
  app.add_flag("--once", once, "serve one client, then exit");
  app.add_option("--drop-every", drop_every, "fault: never send every Nth frame");
  app.add_option("--jitter-ms", jitter_ms, "fault: random extra delay per frame, up to this");
  app.add_option("--stall-at", stall_at, "fault: stop sending at this frame index ...");
  app.add_option("--stall-ms", stall_ms, "... for this long");
  app.add_option(
      "--disconnect-at", disconnect_at,
      "fault (mks1): close the connection at this frame index (the rig goes on; a client "
      "that reconnects gets the frames from then on)");
  app.add_option("--malformed-at", malformed_at, "fault: corrupt the message of this frame index");
  std::string broadcast;
  app.add_option("--broadcast", broadcast,
                 "HOST:PORT: send Vicon's CaptureStart / CaptureStop UDP notification around each "
                 "take (port 30 is Vicon's default)");

  return cli.Run(argc, argv, [&] {
    std::vector<std::filesystem::path> takes;
    if (std::filesystem::exists(std::filesystem::path(session) / "take.json")) {
      takes.push_back(session);
    } else {
      for (const auto& t : ListTakeFolders(session))
        if (take_name.empty() || t.filename() == take_name) takes.push_back(t);
    }
    if (takes.empty())
      throw Error(session + ": no take" + (take_name.empty() ? "" : " named " + take_name));
    signal(SIGINT, OnSignal);
    signal(SIGTERM, OnSignal);
    signal(SIGPIPE, SIG_IGN);
    std::string bc_host;
    int bc_port = 0;
    if (!broadcast.empty()) {
      const auto colon = broadcast.rfind(':');
      bc_port = colon == std::string::npos ? 30 : std::atoi(broadcast.c_str() + colon + 1);
      bc_host = broadcast.substr(0, colon);
      if (bc_port <= 0 || bc_port > 65535) throw UsageError("--broadcast: expected HOST:PORT");
    }
    int64_t packet_id = 0;
    auto notify = [&](bool start, const std::string& name) {
      if (bc_port == 0) return;
      CaptureBroadcast b;
      b.start = start;
      b.name = name;
      b.description = "facemo-rig (simulator)";
      b.packet_id = ++packet_id;
      SendCaptureBroadcast(bc_host, bc_port, b);
    };
    int bound = 0;
    const int listener = TcpListen(host, port, &bound);
    std::printf("%s://%s:%d\n", protocol.c_str(), host.c_str(), bound);
    std::fflush(stdout);
    LogInfo("serving " + std::to_string(takes.size()) + " takes on " + protocol + "://" + host +
            ":" + std::to_string(bound));
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> jitter(0, jitter_ms / 1000.0);
    while (!g_stop) {
      int fd = TcpAccept(listener, g_stop);
      if (fd < 0) break;
      if (protocol == "qtm") {
        const Faults faults{drop_every, stall_at, stall_ms, malformed_at, jitter_ms};
        for (const auto& path : takes) {
          const Take take = ReadTakeFolder(path);
          notify(true, take.manifest.take_id);
          const bool ok = ServeQtm(fd, take, pace == "realtime", faults);
          notify(false, take.manifest.take_id);
          if (!ok) break;
        }
        // Let the client read to the end before closing.
        shutdown(fd, SHUT_WR);
        char drain[256];
        pollfd p{fd, POLLIN, 0};
        while (!g_stop && poll(&p, 1, 2000) > 0 && recv(fd, drain, sizeof drain, 0) > 0) {
        }
        close(fd);
        if (once) break;
        continue;
      }
      for (const auto& path : takes) {
        const Take take = ReadTakeFolder(path);
        const double start = WallSeconds();
        const auto messages = TakeToMessages(
            take, "facemo-rig (simulator) serving " + path.filename().string(), start);
        const Hello hello = std::get<Hello>(messages[0]);
        const Describe describe = std::get<Describe>(messages[1]);
        uint64_t seq = 0;
        auto send = [&](const Message& m) { return SendAll(fd, EncodeMks1(m, seq++)); };
        notify(true, take.manifest.take_id);
        bool alive = SendAll(fd, Mks1StreamHeader());
        int64_t index = -1;
        double skip_until = -1;  // after a disconnect: frames captured before this are lost
        for (const auto& m : messages) {
          if (g_stop) break;
          if (const auto* f = std::get_if<Frame>(&m)) {
            ++index;
            if (f->capture_time_s < skip_until) continue;
            if (pace == "realtime") {
              const double due = f->capture_time_s + jitter(rng);
              while (!g_stop && WallSeconds() < due)
                std::this_thread::sleep_for(
                    std::chrono::duration<double>(std::min(0.005, due - WallSeconds())));
            }
            if (index == stall_at) std::this_thread::sleep_for(std::chrono::milliseconds(stall_ms));
            if (index == disconnect_at) {
              close(fd);
              LogInfo("fault: disconnected at frame index " + std::to_string(index));
              fd = TcpAccept(listener, g_stop);  // the rig goes on; frames meanwhile are lost
              if (fd < 0) break;
              seq = 0;
              alive = SendAll(fd, Mks1StreamHeader()) && send(hello) && send(describe);
              // Realtime: what was captured while nobody listened is gone; fast: ten frames.
              skip_until =
                  pace == "realtime" ? WallSeconds() : f->capture_time_s + 10 / hello.frame_rate_hz;
              continue;
            }
            if (drop_every > 0 && index % drop_every == drop_every - 1) {
              ++seq;  // lost on the way: the sequence shows it
              continue;
            }
            Frame copy = *f;
            copy.send_time_s = WallSeconds();
            std::string bytes = EncodeMks1(copy, seq++);
            if (index == malformed_at) bytes[bytes.size() - 1] ^= 0x5a;  // a bad CRC
            alive = alive && SendAll(fd, bytes);
          } else {
            alive = alive && send(m);
          }
          if (!alive) break;
        }
        notify(false, take.manifest.take_id);
        if (!alive || g_stop) break;
      }
      if (fd >= 0) close(fd);
      if (once) break;
    }
    close(listener);
  });
}
