#include "capture/finalise.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <optional>

#include "capture/device_events.h"
#include "core/error.h"
#include "core/take.h"
#include "drivers/mks1.h"

namespace facemo::capture {
namespace {

namespace fs = std::filesystem;
using namespace facemo::drivers;

// Everything of the journal but the frames' samples (the second pass puts those in place).
struct JournalContents {
  std::optional<Hello> hello;
  std::optional<Describe> describe;
  std::vector<int64_t> numbers;  // frame numbers received, sorted, unique
  int32_t first_tc = -1;         // timecode and subframe of the first frame
  uint8_t first_sub = 0;
  std::vector<AudioChunk> audio;
  std::vector<StreamEvent> events;
  std::string damage;  // a crash mid-write: what could not be read (everything before is used)
};

// Calls fn for every whole message of the journal, reading it in pieces; returns the damage.
std::string ForEachMessage(const fs::path& journal,
                           const std::function<void(DecodedMessage&)>& fn) {
  Mks1Decoder decoder(journal.string());
  std::ifstream in(journal, std::ios::binary);
  std::vector<char> buf(1 << 16);
  std::string damage;
  try {
    while (in) {
      in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      decoder.Feed(buf.data(), static_cast<size_t>(in.gcount()));
      while (auto d = decoder.Next()) fn(*d);
    }
  } catch (const Error& e) {
    damage = e.what();
  }
  if (decoder.pending())
    damage += (damage.empty() ? "" : "; ") + std::to_string(decoder.pending()) +
              " bytes at the end are not a whole message";
  return damage;
}

// First pass: the frame range and the small messages. Memory: the take, not the file.
JournalContents ReadJournalHead(const fs::path& journal) {
  JournalContents j;
  int64_t first_number = 0;
  j.damage = ForEachMessage(journal, [&](DecodedMessage& d) {
    if (auto* h = std::get_if<Hello>(&d.message)) j.hello = *h;
    if (auto* s = std::get_if<Describe>(&d.message)) j.describe = *s;
    if (auto* f = std::get_if<Frame>(&d.message)) {
      if (j.numbers.empty() || f->frame_number < first_number)
        first_number = f->frame_number, j.first_tc = f->timecode_frame, j.first_sub = f->subframe;
      j.numbers.push_back(f->frame_number);
    }
    if (auto* a = std::get_if<AudioChunk>(&d.message)) j.audio.push_back(std::move(*a));
    if (auto* e = std::get_if<StreamEvent>(&d.message)) j.events.push_back(*e);
  });
  if (!j.hello || !j.describe || j.numbers.empty())
    throw Error(journal.string() + ": no frames to make a take from" +
                (j.damage.empty() ? "" : " (" + j.damage + ")"));
  std::sort(j.numbers.begin(), j.numbers.end());
  j.numbers.erase(std::unique(j.numbers.begin(), j.numbers.end()), j.numbers.end());
  return j;
}

// Second pass: every labelled sample into the trajectories (sized by the first pass; samples of
// frames that never came stay occluded). Returns the share of samples that were labelled.
double FillFrames(const fs::path& journal, MarkerTrajectories& m) {
  int64_t labelled = 0, seen = 0;
  ForEachMessage(journal, [&](DecodedMessage& d) {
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
  return seen ? static_cast<double>(labelled) / seen : 0.0;
}

// The chunks in place; samples that never arrived are silence (counted in *missing).
std::optional<Audio> AssembleAudio(const std::vector<AudioChunk>& chunks, int64_t* missing) {
  *missing = 0;
  if (chunks.empty()) return std::nullopt;
  Audio a;
  a.sample_rate_hz = static_cast<int>(chunks.front().sample_rate_hz);
  a.channels = chunks.front().channels;
  int64_t end = 0;
  for (const auto& c : chunks)
    end = std::max<int64_t>(end,
                            c.first_sample + static_cast<int64_t>(c.samples.size() / c.channels));
  a.samples.assign(static_cast<size_t>(end * a.channels), 0.0f);
  int64_t have = 0;
  for (const auto& c : chunks) {
    if (c.channels != a.channels) continue;
    for (size_t i = 0; i < c.samples.size(); ++i)
      a.samples[static_cast<size_t>(c.first_sample * a.channels) + i] = c.samples[i] / 32768.0f;
    have += static_cast<int64_t>(c.samples.size() / c.channels);
  }
  *missing = end - have;
  return a;
}

// What the USB devices said, from the journal's "usb ..." events.
struct DeviceRecords {
  nlohmann::json usb_timecode = nlohmann::json::array();  // one sample a second
  std::vector<std::string> notes;
  std::optional<std::pair<int64_t, Timecode>> first_usb_tc;  // frame, reading
};

// Stream events become the manifest's events (seconds from the first frame); the devices'
// events (capture/device_events.h) their records.
DeviceRecords PlaceEvents(const std::vector<StreamEvent>& events, const MarkerTrajectories& m,
                          TakeManifest& man) {
  DeviceRecords r;
  for (const auto& e : events) {
    const std::optional<DeviceEvent> device = DecodeDeviceEvent(e.kind, e.label);
    if (const auto* reading = device ? std::get_if<UsbTimecodeReading>(&*device) : nullptr) {
      const Timecode& tc = reading->timecode;
      if (!r.first_usb_tc) r.first_usb_tc = std::make_pair(e.frame_number, tc);
      if (r.usb_timecode.empty() || tc.seconds != r.usb_timecode.back()["second"].get<int>())
        r.usb_timecode.push_back(
            {{"frame", e.frame_number}, {"timecode", tc.ToString()}, {"second", tc.seconds}});
      continue;
    }
    if (device && std::holds_alternative<DeviceStatus>(*device)) {
      r.notes.push_back("frame " + std::to_string(e.frame_number) + ": " + e.label);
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
  for (auto& u : r.usb_timecode) u.erase("second");
  return r;
}

// The take's timecode: the rig's on its first frame, else the USB reader's first reading moved
// back to frame 0.
std::optional<Timecode> TakeTimecode(const JournalContents& j, const DeviceRecords& devices,
                                     const MarkerTrajectories& m) {
  const auto rig_standard = Mks1TimecodeStandard(j.hello->timecode_standard);
  if (rig_standard && j.first_tc >= 0) {
    Timecode tc = Timecode::FromFrameNumber(j.first_tc, *rig_standard);
    tc.subframes_per_frame = j.hello->subframes_per_frame;
    tc.subframe = j.first_sub;
    return tc;
  }
  if (!devices.first_usb_tc) return std::nullopt;
  const auto& [frame, tc] = *devices.first_usb_tc;
  const double fps = FramesPerSecond(tc.standard);
  const int64_t tc_frames =
      tc.ToFrameNumber() - std::llround((frame - m.first_frame) / m.rate_hz * fps);
  Timecode t0 = Timecode::FromFrameNumber(std::max<int64_t>(0, tc_frames), tc.standard);
  t0.subframes_per_frame = std::max(1, static_cast<int>(std::lround(m.rate_hz / fps)));
  return t0;
}

// The take's timecode in take.wav as a Broadcast WAV time reference (samples since midnight of
// its first sample, which is the first frame's), so that facemo-sync and any BWF-aware tool place
// the audio by timecode.
BroadcastInfo BroadcastInfoOf(const TakeManifest& man, const Audio& audio, const Hello& hello) {
  BroadcastInfo bext;
  bext.description = man.take_id + (man.sentence.empty() ? "" : ": " + man.sentence);
  bext.originator = "facemo-capture";
  bext.origination_time = man.timecode->ToString().substr(0, 8);
  bext.time_reference =
      static_cast<uint64_t>(std::llround(man.timecode->ToSeconds() * audio.sample_rate_hz));
  bext.coding_history = "A=PCM,F=" + std::to_string(audio.sample_rate_hz) +
                        ",W=16,M=" + (audio.channels == 1 ? "mono" : "multi") + ",T=" + hello.rig;
  return bext;
}

}  // namespace

CaptureStats Finalise(const fs::path& partial, const fs::path& folder, CaptureStats stats,
                      const std::vector<std::string>& notes, const fs::path& video,
                      const nlohmann::json& trigger) {
  const fs::path journal = partial / "journal.mks";
  const JournalContents j = ReadJournalHead(journal);
  Take take;
  auto& m = take.markers;
  m.labels = j.describe->labels;
  m.rate_hz = j.hello->frame_rate_hz;
  m.first_frame = j.numbers.front();
  const int64_t span = j.numbers.back() - m.first_frame + 1;
  if (span > static_cast<int64_t>(j.numbers.size()) * 64 + 1000000)
    throw Error(journal.string() + ": frame numbers span " + std::to_string(span) + " frames for " +
                std::to_string(j.numbers.size()) + " received (impossible)");
  m.Resize(span);  // every sample occluded until a frame fills it
  stats.dropped_frames.clear();
  for (size_t i = 1; i < j.numbers.size(); ++i)
    for (int64_t k = j.numbers[i - 1] + 1; k < j.numbers[i]; ++k) stats.dropped_frames.push_back(k);
  stats.labelled_share = FillFrames(journal, m);
  stats.frames = static_cast<int64_t>(j.numbers.size());
  int64_t audio_missing = 0;
  take.audio = AssembleAudio(j.audio, &audio_missing);

  auto& man = take.manifest;
  man.take_id = folder.filename().string();
  man.subject = j.describe->subject;
  man.sentence = j.describe->sentence;
  man.expression = j.describe->expression;
  man.rig = j.hello->rig;
  man.devices.push_back({"marker-stream", j.hello->rig, "", "mks1"});
  man.dropped_frames = stats.dropped_frames;
  const DeviceRecords devices = PlaceEvents(j.events, m, man);
  man.timecode = TakeTimecode(j, devices, m);
  if (man.timecode && !(Mks1TimecodeStandard(j.hello->timecode_standard) && j.first_tc >= 0))
    man.devices.push_back({"timecode", "USB-MIDI timecode (MTC)", "", ""});
  if (take.audio && man.timecode) take.audio->bext = BroadcastInfoOf(man, *take.audio, *j.hello);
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
  if (!j.damage.empty()) cap["journal_damage"] = j.damage;
  if (!devices.usb_timecode.empty()) cap["usb_timecode"] = devices.usb_timecode;
  if (!devices.notes.empty()) cap["device_notes"] = devices.notes;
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

}  // namespace facemo::capture
