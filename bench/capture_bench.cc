// Capture under load: facemo-bench-capture MODE SECONDS [STALL_MS]. A sender thread streams mks1
// frames of 200 labelled markers at 1000 Hz over loopback TCP, paced on the wall clock; the
// receiver records them. MODE "facemo" is facemo's Capture (receive loop -> queue -> journal
// writer thread); MODE "inline" is the simple baseline: the receive loop writes each message to
// the journal itself (and fsyncs every 0.25 s). With STALL_MS the disk stalls once, that long,
// 10 s in (the writer sleeps). Prints one JSON line: frames, drops, latency percentiles (sender's
// send stamp to the receiver's buffer), the writer's largest queue, peak RSS.

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench/bench_util.h"
#include "capture/capture.h"
#include "core/cli.h"
#include "core/numbers.h"
#include "core/take.h"
#include "drivers/sources.h"

using namespace facemo;
using namespace facemo::drivers;

namespace {

void Serve(int listener, double seconds, std::atomic<bool>& stop) {
  const int fd = TcpAccept(listener, stop);
  if (fd < 0) return;
  uint64_t seq = 0;
  std::vector<std::string> labels;
  for (int i = 0; i < 200; ++i) labels.push_back("M" + std::to_string(i));
  SendAll(fd, Mks1StreamHeader());
  SendAll(fd, EncodeMks1(Hello{1000.0, 0, 1, "bench sender"}, seq++));
  SendAll(fd, EncodeMks1(Describe{"bench", "load", "", "neutral", labels}, seq++));
  const double start = WallSeconds();
  const auto frames = static_cast<int64_t>(seconds * 1000);
  Frame f;
  f.labelled.resize(200 * 4);
  for (int64_t k = 0; k < frames && !stop; ++k) {
    const double due = start + k / 1000.0;
    while (WallSeconds() < due) std::this_thread::sleep_for(std::chrono::microseconds(50));
    f.frame_number = k + 1;
    f.capture_time_s = due;
    for (int m = 0; m < 200; ++m) {
      f.labelled[static_cast<size_t>(m) * 4] = static_cast<float>(m + 0.001 * k);
      f.labelled[static_cast<size_t>(m) * 4 + 1] = static_cast<float>(m);
      f.labelled[static_cast<size_t>(m) * 4 + 2] = 1000.0f;
      f.labelled[static_cast<size_t>(m) * 4 + 3] = 0.2f;
    }
    f.send_time_s = WallSeconds();
    if (!SendAll(fd, EncodeMks1(f, seq++))) break;
  }
  SendAll(fd, EncodeMks1(End{frames}, seq++));
  close(fd);
}

}  // namespace

int main(int argc, char** argv) {
  facemo::Cli cli("bench-capture",
                  "Capture benchmark (see bench/run): a 120 Hz mks1 stream over loopback recorded "
                  "by facemo's capture (journal on a writer thread) or inline, with a disk stall; "
                  "one JSON line on stdout.");
  std::string mode;
  double seconds = 60;
  int stall_ms = 0;
  cli.app()
      .add_option("mode", mode, "facemo or inline")
      ->required()
      ->check(CLI::IsMember({"facemo", "inline"}));
  cli.app()
      .add_option("seconds", seconds, "length of the stream")
      ->required()
      ->check(CLI::Range(0.1, 86400.0));
  cli.app()
      .add_option("stall_ms", stall_ms, "a disk stall every second (ms)")
      ->check(CLI::Range(0, 10000));
  return cli.Run(argc, argv, [&] {
    const auto dir = std::filesystem::temp_directory_path() /
                     ("facemo-bench-capture-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    int port = 0;
    const int listener = TcpListen("127.0.0.1", 0, &port);
    std::atomic<bool> stop{false};
    std::thread sender(Serve, listener, seconds, std::ref(stop));
    auto source = OpenSource("mks1://127.0.0.1:" + std::to_string(port), Pace::kRealtime, 1);
    nlohmann::json j = {{"mode", mode},
                        {"seconds", seconds},
                        {"markers", 200},
                        {"rate_hz", 1000},
                        {"disk_stall_ms", stall_ms}};
    if (mode == "facemo") {
      capture::CaptureOptions o;
      o.session = dir;
      o.take = "load";
      o.status = false;
      if (stall_ms > 0) o.stall_at_s = std::min(10.0, seconds / 2), o.stall_ms = stall_ms;
      const auto t0 = std::chrono::steady_clock::now();
      const auto s = capture::Capture(*source, o, stop);
      j["frames"] = s.frames;
      j["dropped"] = s.dropped_frames.size();
      j["lost_messages"] = s.lost_messages;
      j["latency_p50_ms"] = s.latency_p50_ms;
      j["latency_p99_ms"] = s.latency_p99_ms;
      j["latency_max_ms"] = s.latency_max_ms;
      j["max_writer_queue"] = s.max_queue;
      j["total_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      j["take_mb"] = static_cast<double>(std::filesystem::file_size(dir / "load/take.c3d")) / 1e6;
    } else {
      // Baseline: the receive loop writes and syncs the journal itself.
      const int fd = ::open((dir / "inline.mks").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      std::vector<double> latency;
      int64_t frames = 0, drops = 0, last = 0;
      auto last_sync = std::chrono::steady_clock::now();
      const auto t0 = last_sync;
      bool stalled = false;
      uint64_t seq = 0;
      while (auto d = source->Next(stop)) {
        const std::string bytes = EncodeMks1(d->message, seq++);
        if (stall_ms > 0 && !stalled &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >=
                std::min(10.0, seconds / 2)) {
          std::this_thread::sleep_for(std::chrono::milliseconds(stall_ms));
          stalled = true;
        }
        if (::write(fd, bytes.data(), bytes.size()) != static_cast<ssize_t>(bytes.size())) break;
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - last_sync).count() >= 0.25) {
          ::fdatasync(fd);
          last_sync = now;
        }
        if (const auto* f = std::get_if<Frame>(&d->message)) {
          ++frames;
          if (last && f->frame_number > last + 1) drops += f->frame_number - last - 1;
          last = f->frame_number;
          latency.push_back(f->receive_time_s - f->send_time_s);
        }
        if (std::holds_alternative<End>(d->message)) break;
      }
      ::close(fd);
      j["frames"] = frames;
      j["dropped"] = drops;
      j["latency_p50_ms"] = 1000 * Percentile(latency, 0.5);
      j["latency_p99_ms"] = 1000 * Percentile(latency, 0.99);
      j["latency_max_ms"] =
          latency.empty() ? 0.0 : 1000 * *std::max_element(latency.begin(), latency.end());
      j["total_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    stop = true;
    sender.join();
    close(listener);
    j["peak_rss_mib"] = facemo::bench::PeakRssMiB();
    std::filesystem::remove_all(dir);
    std::printf("%s\n", j.dump().c_str());
  });
}
