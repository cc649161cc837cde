// Crash-safe capture of one take: messages from a MarkerSource go, through a queue, to
// a writer thread that appends them to an append-only journal (a .mks file: every message carries
// its CRC) and flushes it to disk every `sync_interval_s`; the receive path never touches the
// disk. When the take ends the journal is finalised into a take folder (take.c3d, take.wav,
// take.json with the dropped frames, events, reconnects, latency and clock offset), the journal
// kept beside them. After a crash, Recover() finalises whatever the journal holds.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "capture/device_events.h"
#include "drivers/sources.h"

namespace facemo::capture {

// Events from devices beside the marker stream (a USB timecode reader, a footswitch), stamped
// with the host's wall clock: the capture loop places each at the frame received at that moment
// and journals it as an mks1 EVENT, so it is as crash-safe as the frames.
class ExternalEvents {
 public:
  struct Item {
    DeviceEvent event;
    double host_time_s;
  };
  void Push(DeviceEvent event, double host_time_s);
  std::vector<Item> Drain();

 private:
  std::mutex mu_;
  std::vector<Item> items_;
};

struct CaptureOptions {
  std::filesystem::path session;
  std::string take;
  double duration_s = 0;  // 0: until the source ends the take
  // End the take when no frame has come for this long after the last one (a rig that hung);
  // 0: wait for the source without limit (a silence is then noted when frames resume).
  double silence_timeout_s = 0;
  double sync_interval_s = 0.25;  // journal fsync period: at most this much is lost on power loss
  bool status = true;             // a status line on stderr every second
  std::filesystem::path video;    // a reference video recorded beside (copied into the take)
  // Fault injection for tests and benchmarks: the journal writer stalls once, for stall_ms, when
  // it has run for stall_at_s seconds (a disk that stops answering).
  double stall_at_s = -1;
  int stall_ms = 0;
  // What `stop` means when it is set (the manifest's stopped_by): a signal, or the caller's reason.
  const std::atomic<bool>* stopped_by_broadcast = nullptr;
  // The capture trigger's record for take.json's capture.trigger (who was refused), if any.
  std::function<nlohmann::json()> trigger_record;
  ExternalEvents* external = nullptr;  // device events to place on the frames, if any
};

struct CaptureStats {
  int64_t frames = 0;
  std::vector<int64_t> dropped_frames;  // frame numbers that never arrived
  int64_t lost_messages = 0;            // gaps in the sequence numbers
  int reconnects = 0;
  double latency_p50_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;  // rig send -> our buffer
  double clock_offset_ms = 0;  // host minus rig clock, estimated by the minimum of receive - send
  double labelled_share = 0;   // of labelled marker samples that were not occluded
  // "end", "take stop", "duration", "signal", "silence timeout", "disconnect", "error: ..."
  std::string stopped_by;
  size_t max_queue = 0;  // most messages waiting for the journal writer at once
  // Silences of the source: a frame arriving more than max(0.5 s, 20 frame periods) after the
  // one before (a stalled rig or network; the frames may all come, late). Each is a note too.
  int source_silences = 0;
  double longest_silence_s = 0;
};

// Throws facemo::Error when SESSION/TAKE exists, or SESSION/TAKE.partial (a crashed capture
// to recover first). Capture() checks it too; callers check before opening a source.
void CheckNewTake(const CaptureOptions& options);

// Records DIR/TAKE from the source. Refuses an existing take (or a crashed one: recover it
// first). Returns when the take ends, `stop` is set, or the source fails: in every case what
// arrived is finalised into the take folder. Throws facemo::Error only before anything arrived.
CaptureStats Capture(drivers::MarkerSource& source, const CaptureOptions& options,
                     const std::atomic<bool>& stop);

// A take folder from a journal: DIR/TAKE.partial/journal.mks -> DIR/TAKE. Messages after the first
// damaged one (a crash mid-write) are not used; the report says how many bytes were left.
CaptureStats Recover(const std::filesystem::path& partial_folder,
                     const std::filesystem::path& video = {});

}  // namespace facemo::capture
