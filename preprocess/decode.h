// Audio of any media file FFmpeg reads (WAV, FLAC, MP3, MP4, MOV, MKV, ...), decoded with
// libavformat/libavcodec and resampled to mono float at a chosen rate with libswresample.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facemo::preprocess {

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

}  // namespace facemo::preprocess
