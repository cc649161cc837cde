// facemo-rig: a rig simulator. Serves a session's recorded takes over mks1 (docs/formats/mks1.md)
// or the QTM RT protocol (drivers/qtm_server.h, several clients at once) on TCP, at the recorded
// pace or as fast as the client reads, with faults on request: dropped frames, jitter, a stall, a
// disconnect, a malformed message.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <functional>
#include <mutex>
#include <thread>

#include "core/cli.h"
#include "core/error.h"
#include "core/numbers.h"
#include "core/take.h"
#include "drivers/mks1_server.h"
#include "drivers/qtm_server.h"
#include "drivers/sources.h"
#include "drivers/vicon_broadcast.h"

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
      int64_t given = 30;
      if (colon != std::string::npos && !ParseInteger(broadcast.substr(colon + 1), given))
        given = 0;
      bc_host = broadcast.substr(0, colon);
      if (given <= 0 || given > 65535)
        throw UsageError("--broadcast " + broadcast + ": expected HOST:PORT (port 1..65535)");
      bc_port = static_cast<int>(given);
    }
    int64_t packet_id = 0;
    std::function<void(bool, const std::string&)> notify = [&](bool start,
                                                               const std::string& name) {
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
    const RigServeOptions faults{pace == "realtime", drop_every,    stall_at, stall_ms,
                                 malformed_at,       disconnect_at, jitter_ms};
    int clients = 0;
    std::vector<std::thread> qtm_clients;
    std::mutex notify_mutex;
    auto notify_locked = notify;
    notify = [&](bool start, const std::string& name) {
      std::lock_guard<std::mutex> lock(notify_mutex);
      notify_locked(start, name);
    };
    while (!g_stop) {
      int fd = TcpAccept(listener, g_stop);
      if (fd < 0) break;
      if (protocol == "qtm") {
        // Each client its own thread and stream state: a studio's rig is watched by several
        // programs at once.
        const std::string who = "QTM client " + std::to_string(++clients);
        LogInfo(who + " connected");
        qtm_clients.emplace_back([&, fd, who, faults] {
          ServeQtmClient(fd, who, takes, faults, g_stop, notify);
          LogInfo(who + " done");
        });
        if (once) break;
        continue;
      }
      ServeMks1Client(fd, listener, takes, faults, g_stop, notify);
      if (once) break;
    }
    for (auto& t : qtm_clients) t.join();
    close(listener);
  });
}
