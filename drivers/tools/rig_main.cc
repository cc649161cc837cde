// facemo-rig: a rig simulator. Serves a session's recorded takes over mks1 (docs/formats/mks1.md)
// on TCP, at the recorded pace or as fast as the client reads, with faults on request: dropped
// frames, jitter, a stall, a disconnect, a malformed message.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>
#include <thread>

#include "core/cli.h"
#include "core/error.h"
#include "core/take.h"
#include "drivers/sources.h"

using namespace facemo;
using namespace facemo::drivers;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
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
  app.add_option("--protocol", protocol, "mks1 (qtm is planned)")->capture_default_str();
  app.add_option("--pace", pace, "realtime | fast")->capture_default_str();
  app.add_flag("--once", once, "serve one client, then exit");
  app.add_option("--drop-every", drop_every, "fault: never send every Nth frame");
  app.add_option("--jitter-ms", jitter_ms, "fault: random extra delay per frame, up to this");
  app.add_option("--stall-at", stall_at, "fault: stop sending at this frame index ...");
  app.add_option("--stall-ms", stall_ms, "... for this long");
  app.add_option("--disconnect-at", disconnect_at,
                 "fault: close the connection at this frame index (the rig goes on; a client that "
                 "reconnects gets the frames from then on)");
  app.add_option("--malformed-at", malformed_at, "fault: corrupt the message of this frame index");

  return cli.Run(argc, argv, [&] {
    if (protocol != "mks1") throw UsageError("--protocol: only mks1 is served so far");
    if (pace != "realtime" && pace != "fast") throw UsageError("--pace: expected realtime or fast");
    std::vector<std::filesystem::path> takes;
    if (std::filesystem::exists(std::filesystem::path(session) / "take.json")) {
      takes.push_back(session);
    } else {
      for (const auto& t : ListTakeFolders(session))
        if (take_name.empty() || t.filename() == take_name) takes.push_back(t);
    }
    if (takes.empty())
      throw UsageError(session + ": no take" + (take_name.empty() ? "" : " named " + take_name));
    signal(SIGINT, OnSignal);
    signal(SIGTERM, OnSignal);
    signal(SIGPIPE, SIG_IGN);
    int bound = 0;
    const int listener = TcpListen(host, port, &bound);
    std::printf("mks1://%s:%d\n", host.c_str(), bound);
    std::fflush(stdout);
    LogInfo("serving " + std::to_string(takes.size()) + " takes on mks1://" + host + ":" +
            std::to_string(bound));
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> jitter(0, jitter_ms / 1000.0);
    while (!g_stop) {
      int fd = TcpAccept(listener, g_stop);
      if (fd < 0) break;
      for (const auto& path : takes) {
        const Take take = ReadTakeFolder(path);
        const double start = WallSeconds();
        const auto messages = TakeToMessages(
            take, "facemo-rig (simulator) serving " + path.filename().string(), start);
        const Hello hello = std::get<Hello>(messages[0]);
        const Describe describe = std::get<Describe>(messages[1]);
        uint64_t seq = 0;
        auto send = [&](const Message& m) { return SendAll(fd, EncodeMks1(m, seq++)); };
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
        if (!alive || g_stop) break;
      }
      if (fd >= 0) close(fd);
      if (once) break;
    }
    close(listener);
  });
}
