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

#include "core/log.h"
#include "core/error.h"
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

// The take folder from the journal's messages.
CaptureStats Finalise(const fs::path& partial, const fs::path& folder, CaptureStats stats,
                      const std::vector<std::string>& notes, const fs::path& video,
                      const nlohmann::json& trigger) {
  const fs::path journal = partial / "journal.mks";
  // Two passes over the journal, reading it in pieces: the first finds the frame range (and
  // keeps the small messages), the second fills the trajectories. Memory: the take, not the file.
  std::string damage;
  size_t tail = 0;
  auto for_each = [&](const std::function<void(DecodedMessage&)>& fn) {
    Mks1Decoder decoder(journal.string());
    std::ifstream in(journal, std::ios::binary);
    std::vector<char> buf(1 << 16);
    damage.clear();
    try {
      while (in) {
        in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
        decoder.Feed(buf.data(), static_cast<size_t>(in.gcount()));
        while (auto d = decoder.Next()) fn(*d);
      }
    } catch (const Error& e) {
      damage = e.what();  // a crash mid-write: everything before it is used
    }
    tail = decoder.pending();
  };
  std::optional<Hello> hello;
  std::optional<Describe> describe;
  std::vector<int64_t> numbers;
  int64_t first_number = 0;
  int32_t first_tc = -1;
  uint8_t first_sub = 0;
  std::vector<AudioChunk> audio;
  std::vector<StreamEvent> events;
  for_each([&](DecodedMessage& d) {
    if (auto* h = std::get_if<Hello>(&d.message)) hello = *h;
    if (auto* s = std::get_if<Describe>(&d.message)) describe = *s;
    if (auto* f = std::get_if<Frame>(&d.message)) {
      if (numbers.empty() || f->frame_number < first_number)
        first_number = f->frame_number, first_tc = f->timecode_frame, first_sub = f->subframe;
      numbers.push_back(f->frame_number);
    }
    if (auto* a = std::get_if<AudioChunk>(&d.message)) audio.push_back(std::move(*a));
    if (auto* e = std::get_if<StreamEvent>(&d.message)) events.push_back(*e);
  });
  if (tail)
    damage += (damage.empty() ? "" : "; ") + std::to_string(tail) +
              " bytes at the end are not a whole message";
  if (!hello || !describe || numbers.empty())
    throw Error(journal.string() + ": no frames to make a take from" +
                (damage.empty() ? "" : " (" + damage + ")"));
  std::sort(numbers.begin(), numbers.end());
  numbers.erase(std::unique(numbers.begin(), numbers.end()), numbers.end());
  Take take;
  auto& m = take.markers;
  m.labels = describe->labels;
  m.rate_hz = hello->frame_rate_hz;
  m.first_frame = numbers.front();
  const int64_t span = numbers.back() - m.first_frame + 1;
  if (span > static_cast<int64_t>(numbers.size()) * 64 + 1000000)
    throw Error(journal.string() + ": frame numbers span " + std::to_string(span) + " frames for " +
                std::to_string(numbers.size()) + " received (impossible)");
  m.Resize(span);  // every sample occluded until a frame fills it
  stats.dropped_frames.clear();
  for (size_t i = 1; i < numbers.size(); ++i)
    for (int64_t k = numbers[i - 1] + 1; k < numbers[i]; ++k) stats.dropped_frames.push_back(k);
  int64_t labelled = 0, seen = 0;
  const std::string first_damage = damage;
  for_each([&](DecodedMessage& d) {
    const auto* f = std::get_if<Frame>(&d.message);
    if (f == nullptr) return;
    const int64_t fi = f->frame_number - m.first_frame;
    for (int k = 0; k < m.marker_count(); ++k) {
      const float* p = &f->labelled[static_cast<size_t>(k) * 4];
      ++seen;
      if (p[3] < 0) continue;
      ++labelled;
      m.set_position(fi, k, Eigen::Vector3f(p[0], p[1], p[2]));
      m.flags[m.sample_index(fi, k)] = 0;  // measured
      m.residuals_mm[m.sample_index(fi, k)] = p[3];
    }
  });
  damage = first_damage;
  const std::vector<int64_t>& frames = numbers;
  stats.frames = static_cast<int64_t>(frames.size());
  stats.labelled_share = seen ? static_cast<double>(labelled) / seen : 0.0;
  // Audio: the chunks in place; samples that never arrived are silence (and counted).
  int64_t audio_missing = 0;
  if (!audio.empty()) {
    Audio a;
    a.sample_rate_hz = static_cast<int>(audio.front().sample_rate_hz);
    a.channels = audio.front().channels;
    int64_t end = 0;
    for (const auto& c : audio)
      end = std::max<int64_t>(end,
                              c.first_sample + static_cast<int64_t>(c.samples.size() / c.channels));
    a.samples.assign(static_cast<size_t>(end * a.channels), 0.0f);
    int64_t have = 0;
    for (const auto& c : audio) {
      if (c.channels != a.channels) continue;
      for (size_t i = 0; i < c.samples.size(); ++i)
        a.samples[static_cast<size_t>(c.first_sample * a.channels) + i] = c.samples[i] / 32768.0f;
      have += static_cast<int64_t>(c.samples.size() / c.channels);
    }
    audio_missing = end - have;
    take.audio = a;
  }
  auto& man = take.manifest;
  man.take_id = folder.filename().string();
  man.subject = describe->subject;
  man.sentence = describe->sentence;
  man.expression = describe->expression;
  man.rig = hello->rig;
  man.devices.push_back({"marker-stream", hello->rig, "", "mks1"});
  man.dropped_frames = stats.dropped_frames;
  nlohmann::json usb_timecode = nlohmann::json::array();
  std::vector<std::string> device_notes;
  std::optional<std::pair<int64_t, Timecode>> first_usb_tc;
  for (const auto& e : events) {
    if (e.kind == 3 && e.label.rfind("usb timecode ", 0) == 0) {
      // "usb timecode HH:MM:SS:FF STANDARD": one sample a second into the manifest.
      const std::string text = e.label.substr(13);
      const auto space = text.find(' ');
      const auto standard = TimecodeStandardFromName(text.substr(space + 1));
      if (space == std::string::npos || !standard) continue;
      try {
        const Timecode tc = Timecode::Parse(text.substr(0, space), *standard);
        if (!first_usb_tc) first_usb_tc = std::make_pair(e.frame_number, tc);
        if (usb_timecode.empty() || tc.seconds != usb_timecode.back()["second"].get<int>())
          usb_timecode.push_back(
              {{"frame", e.frame_number}, {"timecode", tc.ToString()}, {"second", tc.seconds}});
      } catch (const Error&) {
      }
      continue;
    }
    if (e.kind == 3 && e.label.rfind("usb ", 0) == 0) {
      device_notes.push_back("frame " + std::to_string(e.frame_number) + ": " + e.label);
      continue;
    }
    Event ev;
    ev.kind = e.kind == 0   ? EventKind::kTakeStart
              : e.kind == 1 ? EventKind::kTakeStop
              : e.kind == 2 ? EventKind::kMark
                            : EventKind::kOther;
    ev.time_s = (e.frame_number - m.first_frame) / m.rate_hz;
    ev.label = e.label;
    man.events.push_back(ev);
  }
  for (auto& u : usb_timecode) u.erase("second");
  if (first_usb_tc && !(hello->timecode_standard > 0 && first_tc >= 0)) {
    // The take's timecode from the USB reader: its first reading, moved back to frame 0.
    const auto& [frame, tc] = *first_usb_tc;
    const double fps = FramesPerSecond(tc.standard);
    const int64_t tc_frames =
        tc.ToFrameNumber() - std::llround((frame - m.first_frame) / m.rate_hz * fps);
    Timecode t0 = Timecode::FromFrameNumber(std::max<int64_t>(0, tc_frames), tc.standard);
    t0.subframes_per_frame = std::max(1, static_cast<int>(std::lround(m.rate_hz / fps)));
    man.timecode = t0;
    man.devices.push_back({"timecode", "USB-MIDI timecode (MTC)", "", ""});
  }
  if (hello->timecode_standard > 0 && first_tc >= 0) {
    static const TimecodeStandard standards[] = {
        TimecodeStandard::k24, TimecodeStandard::k25, TimecodeStandard::k2997Drop,
        TimecodeStandard::k2997NonDrop, TimecodeStandard::k30};
    Timecode tc = Timecode::FromFrameNumber(first_tc, standards[hello->timecode_standard - 1]);
    tc.subframes_per_frame = hello->subframes_per_frame;
    tc.subframe = first_sub;
    man.timecode = tc;
  }
  if (take.audio && man.timecode) {
    // The take's timecode goes into take.wav as a Broadcast WAV time reference (samples since
    // midnight of its first sample, which is the first frame's), so that facemo-sync and any
    // BWF-aware tool place the audio by timecode.
    BroadcastInfo bext;
    bext.description = man.take_id + (man.sentence.empty() ? "" : ": " + man.sentence);
    bext.originator = "facemo-capture";
    bext.origination_time = man.timecode->ToString().substr(0, 8);
    bext.time_reference =
        static_cast<uint64_t>(std::llround(man.timecode->ToSeconds() * take.audio->sample_rate_hz));
    bext.coding_history = "A=PCM,F=" + std::to_string(take.audio->sample_rate_hz) +
                          ",W=16,M=" + (take.audio->channels == 1 ? "mono" : "multi") +
                          ",T=" + hello->rig;
    take.audio->bext = bext;
  }
  nlohmann::json cap = {{"frames_received", stats.frames},
                        {"dropped_frame_count", stats.dropped_frames.size()},
                        {"lost_messages", stats.lost_messages},
                        {"reconnects", stats.reconnects},
                        {"latency_p50_ms", stats.latency_p50_ms},
                        {"latency_p99_ms", stats.latency_p99_ms},
                        {"latency_max_ms", stats.latency_max_ms},
                        {"clock_offset_ms", stats.clock_offset_ms},
                        {"labelled_share", stats.labelled_share},
                        {"audio_samples_missing", audio_missing},
                        {"stopped_by", stats.stopped_by},
                        {"max_writer_queue", stats.max_queue},
                        {"source_silences", stats.source_silences},
                        {"longest_silence_s", stats.longest_silence_s},
                        {"notes", notes}};
  if (!damage.empty()) cap["journal_damage"] = damage;
  if (!usb_timecode.empty()) cap["usb_timecode"] = usb_timecode;
  if (!device_notes.empty()) cap["device_notes"] = device_notes;
  if (!trigger.is_null()) cap["trigger"] = trigger;
  man.extra["capture"] = cap;
  take.attachments["journal"] = "journal.mks";
  if (!video.empty()) {
    const fs::path copy = partial / ("video" + video.extension().string());
    fs::copy_file(video, copy, fs::copy_options::overwrite_existing);
    take.video = copy;
    man.devices.push_back({"video", video.filename().string(), "", "reference video"});
  }
  WriteTakeFolder(partial, take);
  fs::rename(partial, folder);
  return stats;
}

}  // namespace

void ExternalEvents::Push(uint8_t kind, std::string label, double host_time_s) {
  std::lock_guard<std::mutex> l(mu_);
  items_.push_back({kind, std::move(label), host_time_s});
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
  std::vector<double> latency;
  double min_delta = 1e300;
  std::optional<uint64_t> last_seq;
  double first_receive = 0, last_status = 0, last_receive = 0;
  std::vector<std::string> silence_notes;
  int64_t status_frames = 0, status_samples = 0, status_labelled = 0;
  {
    JournalWriter journal(partial / "journal.mks", o.sync_interval_s, o.stall_at_s, o.stall_ms);
    journal.Push(Mks1StreamHeader());
    uint64_t seq = 0;
    int64_t last_frame = std::numeric_limits<int64_t>::min(), drops = 0;
    bool have_hello = false, have_describe = false;
    double rate_hz = 0;
    // The source is read with `halt`, which a watchdog sets when `stop` is set or, with a silence
    // timeout, when no frame has come for that long since the last one.
    std::atomic<bool> halt{false}, timed_out{false}, done{false};
    std::atomic<double> last_frame_at{0.0};
    std::thread watchdog([&] {
      while (!done) {
        if (stop) halt = true;
        const double last = last_frame_at;
        if (o.silence_timeout_s > 0 && last > 0 && WallSeconds() - last > o.silence_timeout_s) {
          timed_out = true;
          halt = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    struct JoinAtExit {
      std::atomic<bool>& done;
      std::thread& t;
      ~JoinAtExit() {
        done = true;
        t.join();
      }
    } join_watchdog{done, watchdog};
    auto halted_by = [&]() -> std::string {
      if (stop)
        return o.stopped_by_broadcast && *o.stopped_by_broadcast ? "capture stop broadcast"
                                                                 : "signal";
      return "silence timeout";
    };
    try {
      for (;;) {
        if (stop || timed_out) {
          stats.stopped_by = halted_by();
          break;
        }
        std::optional<DecodedMessage> d = source.Next(halt);
        if (!d) {
          stats.stopped_by = halt                   ? halted_by()
                             : source.notes.empty() ? "end of stream"
                                                    : "disconnect";
          break;
        }
        if (last_seq && d->sequence > *last_seq + 1)
          stats.lost_messages += static_cast<int64_t>(d->sequence - *last_seq - 1);
        last_seq = d->sequence;
        // A reconnect repeats HELLO and DESCRIBE: the journal keeps the first.
        if (std::holds_alternative<Hello>(d->message)) {
          last_seq.reset();
          if (have_hello) continue;
          have_hello = true;
        }
        if (std::holds_alternative<Describe>(d->message)) {
          if (have_describe) continue;
          have_describe = true;
        }
        journal.Push(EncodeMks1(d->message, seq++));
        if (const auto* f = std::get_if<Frame>(&d->message); f && o.external && have_hello) {
          // Device events: at the frame received when they happened.
          for (auto& e : o.external->Drain()) {
            const int64_t back = std::llround((f->receive_time_s - e.host_time_s) * rate_hz);
            journal.Push(EncodeMks1(
                StreamEvent{e.kind, f->frame_number - std::max<int64_t>(0, back), e.label}, seq++));
          }
        }
        if (const auto* h = std::get_if<Hello>(&d->message)) rate_hz = h->frame_rate_hz;
        if (const auto* f = std::get_if<Frame>(&d->message)) {
          ++stats.frames;
          if (last_frame != std::numeric_limits<int64_t>::min() && f->frame_number > last_frame + 1)
            drops += f->frame_number - last_frame - 1;
          last_frame = std::max(last_frame, f->frame_number);
          const double delta = f->receive_time_s - f->send_time_s;
          min_delta = std::min(min_delta, delta);
          latency.push_back(delta);
          if (first_receive == 0) first_receive = last_status = f->receive_time_s;
          const double silence = f->receive_time_s - last_receive;
          if (last_receive > 0 && rate_hz > 0 && silence > std::max(0.5, 20.0 / rate_hz)) {
            ++stats.source_silences;
            stats.longest_silence_s = std::max(stats.longest_silence_s, silence);
            char line[160];
            std::snprintf(line, sizeof line,
                          "the source sent no frame for %.2f s before frame %lld", silence,
                          static_cast<long long>(f->frame_number));
            if (o.status) std::fprintf(stderr, "\n");
            LogWarning(source.name() + ": " + line);
            if (silence_notes.size() < 20) silence_notes.push_back(line);
          }
          last_receive = f->receive_time_s;
          last_frame_at = WallSeconds();
          if (o.duration_s > 0 && f->receive_time_s - first_receive >= o.duration_s) {
            stats.stopped_by = "duration";
            break;
          }
          for (size_t k = 3; k < f->labelled.size(); k += 4) {
            ++status_samples;
            status_labelled += f->labelled[k] >= 0;
          }
          if (o.status && f->receive_time_s - last_status >= 1.0) {
            const double fps = (stats.frames - status_frames) / (f->receive_time_s - last_status);
            int gaps = 0;  // markers not seen in this frame
            for (size_t k = 3; k < f->labelled.size(); k += 4) gaps += f->labelled[k] < 0;
            std::fprintf(stderr,
                         "\rfacemo-capture: %lld frames, %.0f fps, latency p50 %.2f ms p99 %.2f "
                         "ms, %lld dropped, %.1f %% labelled, %d markers in gaps now   ",
                         static_cast<long long>(stats.frames), fps, 1000 * Percentile(latency, 0.5),
                         1000 * Percentile(latency, 0.99), static_cast<long long>(drops),
                         status_samples ? 100.0 * status_labelled / status_samples : 0.0, gaps);
            status_samples = status_labelled = 0;
            last_status = f->receive_time_s;
            status_frames = stats.frames;
          }
        }
        if (const auto* e = std::get_if<StreamEvent>(&d->message); e && e->kind == 1) {
          stats.stopped_by = "take stop";
          // END may follow; the take is over either way.
        }
        if (std::holds_alternative<End>(d->message)) {
          stats.stopped_by = "end";
          break;
        }
        if (!journal.error().empty()) {
          stats.stopped_by = "error: " + journal.error();
          break;
        }
      }
    } catch (const Error& e) {
      stats.stopped_by = std::string("error: ") + e.what();  // what arrived so far is kept
      LogWarning(std::string(e.what()) + ": the take so far is kept");
    }
    journal.Close();
    stats.max_queue = journal.max_queue();
    if (!journal.error().empty()) LogWarning(partial.string() + ": " + journal.error());
    if (o.status && stats.frames) std::fprintf(stderr, "\n");
  }
  stats.reconnects = source.reconnects();
  std::vector<std::string> notes = source.notes;
  if (stats.stopped_by == "silence timeout") {
    char line[160];
    std::snprintf(line, sizeof line,
                  "the take ended when the source had sent no frame for %.2f s (silence timeout)",
                  o.silence_timeout_s);
    LogWarning(source.name() + ": " + line);
    notes.push_back(line);
  }
  notes.insert(notes.end(), silence_notes.begin(), silence_notes.end());
  if (stats.source_silences > static_cast<int>(silence_notes.size()))
    notes.push_back(std::to_string(stats.source_silences - silence_notes.size()) +
                    " more silences of the source");
  if (!latency.empty() && min_delta < -0.001) {
    // Frames arrived before their own capture time: a replay faster than real time.
    notes.push_back(
        "the source ran ahead of its capture clock (a fast replay): latency not measured");
    latency.clear();
  }
  if (!latency.empty()) {
    stats.latency_p50_ms = 1000 * Percentile(latency, 0.5);
    stats.latency_p99_ms = 1000 * Percentile(latency, 0.99);
    stats.latency_max_ms = 1000 * *std::max_element(latency.begin(), latency.end());
    stats.clock_offset_ms = 1000 * min_delta;
  }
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
