// Media files through FFmpeg's libraries: what a file holds (ProbeMedia, for facemo-info), its
// audio decoded with libavformat/libavcodec and resampled to mono float at a chosen rate with
// libswresample (DecodeAudio), and the time of day it says it starts at (ReadMediaTimecode).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facemo {

struct DecodedAudio {
  int rate_hz = 0;
  std::vector<float> samples;  // mono (channels averaged), full scale +-1
  int source_rate_hz = 0;
  int source_channels = 0;
  std::string codec;          // e.g. "aac", "mp3", "pcm_s24le"
  double start_time_s = 0.0;  // the stream's start time in the container (edit lists applied)
};

// Throws facemo::Error naming the file when it has no audio stream or cannot be decoded.
// keep_codec_delay: keep the encoder delay (priming) that FFmpeg normally drops, as a decoder
// without gapless information would; shows the codec delay that sync then measures.
DecodedAudio DecodeAudio(const std::filesystem::path& path, int rate_hz,
                         bool keep_codec_delay = false);

// The time of day a recording says its audio starts at: a Broadcast WAV's bext time reference
// (samples since midnight: exact), or a container's SMPTE timecode (MOV/MP4 tmcd track, MXF or
// MKV `timecode` tag), which labels the first video frame and so places the audio to within a
// frame. Timecode labels are read by FFmpeg (av_timecode_init_from_string, drop-frame honoured)
// at the video stream's frame rate; frame n of 29.97 fps timecode sits at n * 1001 / 30000 s.
struct MediaTimecode {
  std::string source;          // "bext" or "container"
  std::string label;           // "HH:MM:SS:FF" as the container says it, or "" for bext
  double frame_rate = 0.0;     // of the timecode (container only)
  double audio_start_s = 0.0;  // seconds since midnight of the first audio sample
  double tolerance_s = 0.0;    // how far the audio can truly be from audio_start_s (0: exact)
};

// nullopt when the file carries no time reference (or a zero one), or a timecode tag that is not
// a timecode at the video's rate (then a warning names the file and the tag). Throws
// facemo::Error naming the file when it cannot be opened.
std::optional<MediaTimecode> ReadMediaTimecode(const std::filesystem::path& path);

// One stream of a media file as FFmpeg's demuxer reports it.
struct MediaStream {
  int index = 0;
  std::string type;           // "video", "audio", "data", "subtitle", "attachment", "unknown"
  std::string codec;          // e.g. "h264", "aac", "pcm_s24le"; "" when FFmpeg has no decoder name
  int width = 0, height = 0;  // video
  double frame_rate = 0;      // video: the average frame rate
  int sample_rate_hz = 0, channels = 0;  // audio
  double duration_s = 0;                 // 0 when the container does not say
};

struct MediaInfo {
  std::string container;  // FFmpeg's demuxer names, e.g. "mov,mp4,m4a,3gp,3g2,mj2"
  double duration_s = 0;
  int64_t bytes = 0;
  std::vector<MediaStream> streams;
  std::optional<MediaTimecode> timecode;  // ReadMediaTimecode's answer
  bool HasAudio() const;
  bool HasVideo() const;
};

// Throws facemo::Error naming the file when FFmpeg cannot open it or read its streams.
MediaInfo ProbeMedia(const std::filesystem::path& path);

}  // namespace facemo
