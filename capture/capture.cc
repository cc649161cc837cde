#include "capture/capture.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <fstream>
#include <functional>
#include <mutex>
#include <thread>

#include "capture/finalise.h"
#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/take.h"

namespace facemo::capture {
namespace {

namespace fs = std::filesystem;
using namespace facemo::drivers;

// The writer thread: appends encoded messages to the journal, fsyncs it periodically. A write
// error (disk full) is kept and reported; the receive side then stops the take.
class JournalWriter {
 public:
  JournalWriter(const fs::path& path, double sync_interval_s, double stall_at_s = -1,
                int stall_ms = 0)
      : sync_s_(sync_interval_s), stall_at_s_(stall_at_s), stall_ms_(stall_ms) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd_ < 0)
      throw Error(path.string() + ": cannot create the journal: " + std::strerror(errno));
    thread_ = std::thread([this] { Run(); });
  }
  ~JournalWriter() { Close(); }
  void Push(std::string bytes) {
    {
      std::lock_guard<std::mutex> l(mu_);
      queue_.push_back(std::move(bytes));
      max_queue_ = std::max(max_queue_, queue_.size());
    }
    cv_.notify_one();
  }
  // Writes what is queued, fsyncs, stops the thread.
  void Close() {
    {
      std::lock_guard<std::mutex> l(mu_);
      if (closing_) return;
      closing_ = true;
    }
    cv_.notify_one();
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) {
      ::fsync(fd_);
      ::close(fd_);
      fd_ = -1;
    }
  }
  std::string error() const {
    std::lock_guard<std::mutex> l(mu_);
    return error_;
  }
  size_t max_queue() const { return max_queue_; }

 private:
  void Run() {
    const auto start = std::chrono::steady_clock::now();
    auto last_sync = start;
    for (;;) {
      if (stall_at_s_ >= 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >=
              stall_at_s_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(stall_ms_));  // the disk stalls
        stall_at_s_ = -1;
      }
      std::deque<std::string> batch;
      {
        std::unique_lock<std::mutex> l(mu_);
        cv_.wait_for(l, std::chrono::milliseconds(50), [&] { return !queue_.empty() || closing_; });
        batch.swap(queue_);
        if (batch.empty() && closing_) return;
      }
      for (const auto& b : batch) {
        size_t done = 0;
        while (done < b.size() && error().empty()) {
          const ssize_t n = ::write(fd_, b.data() + done, b.size() - done);
          if (n < 0 && errno == EINTR) continue;
          if (n <= 0) {
            std::lock_guard<std::mutex> l(mu_);
            error_ = std::string("journal write failed: ") + std::strerror(errno);
            break;
          }
          done += static_cast<size_t>(n);
        }
      }
      const auto now = std::chrono::steady_clock::now();
      if (std::chrono::duration<double>(now - last_sync).count() >= sync_s_) {
        ::fdatasync(fd_);
        last_sync = now;
      }
    }
  }

  double sync_s_;
  double stall_at_s_;
  int stall_ms_;
  int fd_ = -1;
  std::thread thread_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::string> queue_;
  size_t max_queue_ = 0;
  bool closing_ = false;
  std::string error_;
};

// The receiving side's view of the frames as they come: latency (receive minus send, the rig's
// clock offset by the minimum), drops in the frame numbers, silences of the source, the status
// line once a second; at the end the take's notes and the latency percentiles.
class FrameMonitor {
 public:
  FrameMonitor(const CaptureOptions& o, std::string source, CaptureStats& stats)
      : o_(o), source_(std::move(source)), stats_(stats) {}

  // False when --duration is reached with this frame (it is journalled and counted).
  bool OnFrame(const Frame& f, double rate_hz) {
    ++stats_.frames;
    if (last_frame_ != std::numeric_limits<int64_t>::min() && f.frame_number > last_frame_ + 1)
      drops_ += f.frame_number - last_frame_ - 1;
    last_frame_ = std::max(last_frame_, f.frame_number);
    const double delta = f.receive_time_s - f.send_time_s;
    min_delta_ = std::min(min_delta_, delta);
    latency_.push_back(delta);
    if (first_receive_ == 0) first_receive_ = last_status_ = f.receive_time_s;
    const double silence = f.receive_time_s - last_receive_;
    if (last_receive_ > 0 && rate_hz > 0 && silence > std::max(0.5, 20.0 / rate_hz)) {
      ++stats_.source_silences;
      stats_.longest_silence_s = std::max(stats_.longest_silence_s, silence);
      char line[160];
      std::snprintf(line, sizeof line, "the source sent no frame for %.2f s before frame %lld",
                    silence, static_cast<long long>(f.frame_number));
      if (o_.status) std::fprintf(stderr, "\n");
      LogWarning(source_ + ": " + line);
      if (silence_notes_.size() < 20) silence_notes_.push_back(line);
    }
    last_receive_ = f.receive_time_s;
    if (o_.duration_s > 0 && f.receive_time_s - first_receive_ >= o_.duration_s) return false;
    for (size_t k = 3; k < f.labelled.size(); k += 4) {
      ++status_samples_;
      status_labelled_ += f.labelled[k] >= 0;
    }
    if (o_.status && f.receive_time_s - last_status_ >= 1.0) Status(f);
    return true;
  }

  // The notes of the take (the source's, then the monitor's), and the latency into the stats.
  std::vector<std::string> Finish(std::vector<std::string> notes) {
    if (stats_.stopped_by == "silence timeout") {
      char line[160];
      std::snprintf(line, sizeof line,
                    "the take ended when the source had sent no frame for %.2f s (silence "
                    "timeout)",
                    o_.silence_timeout_s);
      LogWarning(source_ + ": " + line);
      notes.push_back(line);
    }
    notes.insert(notes.end(), silence_notes_.begin(), silence_notes_.end());
    if (stats_.source_silences > static_cast<int>(silence_notes_.size()))
      notes.push_back(std::to_string(stats_.source_silences - silence_notes_.size()) +
                      " more silences of the source");
    if (!latency_.empty() && min_delta_ < -0.001) {
      // Frames arrived before their own capture time: a replay faster than real time.
      notes.push_back(
          "the source ran ahead of its capture clock (a fast replay): latency not measured");
      latency_.clear();
    }
    if (!latency_.empty()) {
      stats_.latency_p50_ms = 1000 * Percentile(latency_, 0.5);
      stats_.latency_p99_ms = 1000 * Percentile(latency_, 0.99);
      stats_.latency_max_ms = 1000 * *std::max_element(latency_.begin(), latency_.end());
      stats_.clock_offset_ms = 1000 * min_delta_;
    }
    return notes;
  }

 private:
  void Status(const Frame& f) {
    const double fps = (stats_.frames - status_frames_) / (f.receive_time_s - last_status_);
    int gaps = 0;  // markers not seen in this frame
    for (size_t k = 3; k < f.labelled.size(); k += 4) gaps += f.labelled[k] < 0;
    std::fprintf(stderr,
                 "\rfacemo-capture: %lld frames, %.0f fps, latency p50 %.2f ms p99 %.2f "
                 "ms, %lld dropped, %.1f %% labelled, %d markers in gaps now   ",
                 static_cast<long long>(stats_.frames), fps, 1000 * Percentile(latency_, 0.5),
                 1000 * Percentile(latency_, 0.99), static_cast<long long>(drops_),
                 status_samples_ ? 100.0 * status_labelled_ / status_samples_ : 0.0, gaps);
    status_samples_ = status_labelled_ = 0;
    last_status_ = f.receive_time_s;
    status_frames_ = stats_.frames;
  }

  const CaptureOptions& o_;
  std::string source_;
  CaptureStats& stats_;
  std::vector<double> latency_;
  double min_delta_ = 1e300;
  double first_receive_ = 0, last_status_ = 0, last_receive_ = 0;
  int64_t last_frame_ = std::numeric_limits<int64_t>::min(), drops_ = 0;
  std::vector<std::string> silence_notes_;
  int64_t status_frames_ = 0, status_samples_ = 0, status_labelled_ = 0;
};

// Sets `halt` when `stop` is set or, with a silence timeout, when no frame has come for that
// long since the last one (FrameArrived); stops and joins its thread when destroyed.
class Watchdog {
 public:
  Watchdog(const std::atomic<bool>& stop, double silence_timeout_s)
      : thread_([this, &stop, silence_timeout_s] {
          while (!done_) {
            if (stop) halt_ = true;
            const double last = last_frame_at_;
            if (silence_timeout_s > 0 && last > 0 && WallSeconds() - last > silence_timeout_s) {
              timed_out_ = true;
              halt_ = true;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
          }
        }) {}
  ~Watchdog() {
    done_ = true;
    thread_.join();
  }
  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;

  const std::atomic<bool>& halt() const { return halt_; }
  bool timed_out() const { return timed_out_; }
  void FrameArrived() { last_frame_at_ = WallSeconds(); }

 private:
  std::atomic<bool> halt_{false}, timed_out_{false}, done_{false};
  std::atomic<double> last_frame_at_{0.0};
  std::thread thread_;  // last: it starts once the flags exist
};

// What the receive loop keeps between messages: the journal's sequence, the last sequence number
// received (lost messages), whether HELLO and DESCRIBE are in, the frame rate.
struct StreamState {
  uint64_t seq = 0;
  std::optional<uint64_t> last_seq;
  bool have_hello = false, have_describe = false;
  double rate_hz = 0;
};

// Journals one message (and the device events due at a frame). Returns true when the take ends
// with it (stats.stopped_by says why).
bool JournalMessage(const DecodedMessage& d, const CaptureOptions& o, StreamState& st,
                    JournalWriter& journal, FrameMonitor& monitor, Watchdog& watchdog,
                    CaptureStats& stats) {
  if (st.last_seq && d.sequence > *st.last_seq + 1)
    stats.lost_messages += static_cast<int64_t>(d.sequence - *st.last_seq - 1);
  st.last_seq = d.sequence;
  // A reconnect repeats HELLO and DESCRIBE: the journal keeps the first.
  if (std::holds_alternative<Hello>(d.message)) {
    st.last_seq.reset();
    if (st.have_hello) return false;
    st.have_hello = true;
  }
  if (std::holds_alternative<Describe>(d.message)) {
    if (st.have_describe) return false;
    st.have_describe = true;
  }
  journal.Push(EncodeMks1(d.message, st.seq++));
  if (const auto* f = std::get_if<Frame>(&d.message); f && o.external && st.have_hello) {
    // Device events: at the frame received when they happened.
    for (auto& e : o.external->Drain()) {
      const int64_t back = std::llround((f->receive_time_s - e.host_time_s) * st.rate_hz);
      JournalLabel l = EncodeDeviceEvent(e.event);
      journal.Push(EncodeMks1(
          StreamEvent{l.kind, f->frame_number - std::max<int64_t>(0, back), std::move(l.label)},
          st.seq++));
    }
  }
  if (const auto* h = std::get_if<Hello>(&d.message)) st.rate_hz = h->frame_rate_hz;
  if (const auto* f = std::get_if<Frame>(&d.message)) {
    watchdog.FrameArrived();
    if (!monitor.OnFrame(*f, st.rate_hz)) {
      stats.stopped_by = "duration";
      return true;
    }
  }
  if (const auto* e = std::get_if<StreamEvent>(&d.message); e && e->kind == 1) {
    stats.stopped_by = "take stop";
    // END may follow; the take is over either way.
  }
  if (std::holds_alternative<End>(d.message)) {
    stats.stopped_by = "end";
    return true;
  }
  if (!journal.error().empty()) {
    stats.stopped_by = "error: " + journal.error();
    return true;
  }
  return false;
}

// The source into partial/journal.mks until it ends, is stopped or fails; what arrived is kept
// whatever ends it.
void Record(MarkerSource& source, const CaptureOptions& o, const std::atomic<bool>& stop,
            const fs::path& partial, FrameMonitor& monitor, CaptureStats& stats) {
  JournalWriter journal(partial / "journal.mks", o.sync_interval_s, o.stall_at_s, o.stall_ms);
  journal.Push(Mks1StreamHeader());
  StreamState st;
  // The source is read with the watchdog's `halt`.
  Watchdog watchdog(stop, o.silence_timeout_s);
  auto halted_by = [&]() -> std::string {
    if (stop)
      return o.stopped_by_broadcast && *o.stopped_by_broadcast ? "capture stop broadcast"
                                                               : "signal";
    return "silence timeout";
  };
  try {
    for (;;) {
      if (stop || watchdog.timed_out()) {
        stats.stopped_by = halted_by();
        break;
      }
      std::optional<DecodedMessage> d = source.Next(watchdog.halt());
      if (!d) {
        stats.stopped_by = watchdog.halt()        ? halted_by()
                           : source.notes.empty() ? "end of stream"
                                                  : "disconnect";
        break;
      }
      if (JournalMessage(*d, o, st, journal, monitor, watchdog, stats)) break;
    }
  } catch (const Error& e) {
    stats.stopped_by = std::string("error: ") + e.what();  // what arrived so far is kept
    LogWarning(std::string(e.what()) + ": the take so far is kept");
  }
  journal.Close();
  stats.max_queue = journal.max_queue();
  if (!journal.error().empty()) {
    LogWarning(partial.string() + ": " + journal.error());
    // The writer can fail after the last message was received (a fast source queues the whole
    // take before the disk fills): the take then lacks what the journal could not hold, and
    // says so as an error whatever ended the stream.
    if (stats.stopped_by.rfind("error", 0) != 0) stats.stopped_by = "error: " + journal.error();
  }
  if (o.status && stats.frames) std::fprintf(stderr, "\n");
}

}  // namespace

void ExternalEvents::Push(DeviceEvent event, double host_time_s) {
  std::lock_guard<std::mutex> l(mu_);
  items_.push_back({std::move(event), host_time_s});
}

std::vector<ExternalEvents::Item> ExternalEvents::Drain() {
  std::lock_guard<std::mutex> l(mu_);
  std::vector<Item> out;
  out.swap(items_);
  return out;
}

void CheckNewTake(const CaptureOptions& o) {
  const fs::path folder = o.session / o.take;
  const fs::path partial = o.session / (o.take + ".partial");
  if (fs::exists(folder))
    throw Error(folder.string() + ": the take exists (nothing is overwritten)");
  if (fs::exists(partial))
    throw Error(partial.string() + ": an unfinished capture is there: facemo-capture --recover " +
                partial.string());
}

CaptureStats Capture(MarkerSource& source, const CaptureOptions& o, const std::atomic<bool>& stop) {
  CheckNewTake(o);
  const fs::path folder = o.session / o.take;
  const fs::path partial = o.session / (o.take + ".partial");
  if (!o.video.empty() && !fs::is_regular_file(o.video))
    throw Error("--video " + o.video.string() + ": no such file");
  fs::create_directories(partial);
  CaptureStats stats;
  FrameMonitor monitor(o, source.name(), stats);
  Record(source, o, stop, partial, monitor, stats);
  stats.reconnects = source.reconnects();
  const std::vector<std::string> notes = monitor.Finish(source.notes);
  if (stats.frames == 0) {
    std::error_code ec;
    fs::remove_all(partial, ec);
    throw Error(source.name() + ": no frame arrived (" + stats.stopped_by + ")");
  }
  return Finalise(partial, folder, stats, notes, o.video,
                  o.trigger_record ? o.trigger_record() : nlohmann::json());
}

CaptureStats Recover(const fs::path& partial_folder, const fs::path& video) {
  fs::path p = partial_folder;
  if (p.filename().empty()) p = p.parent_path();
  const std::string name = p.filename().string();
  if (name.size() <= 8 || name.substr(name.size() - 8) != ".partial")
    throw UsageError(p.string() + ": expected the NAME.partial folder of an unfinished capture");
  if (!fs::exists(p / "journal.mks")) throw Error(p.string() + ": no journal.mks in it");
  const fs::path folder = p.parent_path() / name.substr(0, name.size() - 8);
  if (fs::exists(folder))
    throw Error(folder.string() + ": the take exists (nothing is overwritten)");
  // A capture killed while it finalised leaves temporary files of the atomic writer
  // ("take.c3d.tmp-PID-N"): never parts of the take, they go before it is written again.
  for (const auto& entry : fs::directory_iterator(p)) {
    if (entry.is_regular_file() &&
        entry.path().filename().string().find(".tmp-") != std::string::npos)
      fs::remove(entry.path());
  }
  CaptureStats stats;
  stats.stopped_by = "recovered from the journal";
  return Finalise(p, folder, stats,
                  {"recovered after an interrupted capture: latency not measured"}, video,
                  nlohmann::json());
}

}  // namespace facemo::capture
