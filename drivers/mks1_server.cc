#include "drivers/mks1_server.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <string>
#include <thread>
#include <variant>

#include "core/log.h"
#include "core/take.h"
#include "drivers/mks1.h"
#include "drivers/sources.h"

namespace facemo::drivers {

void ServeMks1Client(int fd, int listener, const std::vector<std::filesystem::path>& takes,
                     const RigServeOptions& o, const std::atomic<bool>& stop,
                     const std::function<void(bool, const std::string&)>& notify) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> jitter(0, o.jitter_ms / 1000.0);
  for (const auto& path : takes) {
    const Take take = ReadTakeFolder(path);
    const double start = WallSeconds();
    const auto messages =
        TakeToMessages(take, "facemo-rig (simulator) serving " + path.filename().string(), start);
    const Hello hello = std::get<Hello>(messages[0]);
    const Describe describe = std::get<Describe>(messages[1]);
    uint64_t seq = 0;
    auto send = [&](const Message& m) { return SendAll(fd, EncodeMks1(m, seq++)); };
    notify(true, take.manifest.take_id);
    bool alive = SendAll(fd, Mks1StreamHeader());
    int64_t index = -1;
    double skip_until = -1;  // after a disconnect: frames captured before this are lost
    for (const auto& m : messages) {
      if (stop) break;
      if (const auto* f = std::get_if<Frame>(&m)) {
        ++index;
        if (f->capture_time_s < skip_until) continue;
        if (o.realtime) {
          const double due = f->capture_time_s + jitter(rng);
          while (!stop && WallSeconds() < due)
            std::this_thread::sleep_for(
                std::chrono::duration<double>(std::min(0.005, due - WallSeconds())));
        }
        if (index == o.stall_at) std::this_thread::sleep_for(std::chrono::milliseconds(o.stall_ms));
        if (index == o.disconnect_at) {
          close(fd);
          LogInfo("fault: disconnected at frame index " + std::to_string(index));
          fd = TcpAccept(listener, stop);  // the rig goes on; frames meanwhile are lost
          if (fd < 0) break;
          seq = 0;
          alive = SendAll(fd, Mks1StreamHeader()) && send(hello) && send(describe);
          // Realtime: what was captured while nobody listened is gone; fast: ten frames.
          skip_until = o.realtime ? WallSeconds() : f->capture_time_s + 10 / hello.frame_rate_hz;
          continue;
        }
        if (o.drop_every > 0 && index % o.drop_every == o.drop_every - 1) {
          ++seq;  // lost on the way: the sequence shows it
          continue;
        }
        Frame copy = *f;
        copy.send_time_s = WallSeconds();
        std::string bytes = EncodeMks1(copy, seq++);
        if (index == o.malformed_at) bytes[bytes.size() - 1] ^= 0x5a;  // a bad CRC
        alive = alive && SendAll(fd, bytes);
      } else {
        alive = alive && send(m);
      }
      if (!alive) break;
    }
    notify(false, take.manifest.take_id);
    if (!alive || stop) break;
  }
  if (fd >= 0) close(fd);
}

}  // namespace facemo::drivers
