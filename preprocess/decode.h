// Audio of any media file FFmpeg reads (WAV, FLAC, MP3, MP4, MOV, MKV, ...), decoded with
// libavformat/libavcodec and resampled to mono float at a chosen rate with libswresample.
#pragma once

#include <filesystem>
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

}  // namespace facemo::preprocess
