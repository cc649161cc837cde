// WAV and Broadcast WAV (EBU Tech 3285) through libsndfile: any sample rate and channel count,
// PCM int16/int24/int32 or float32. The `bext` chunk's TimeReference (samples since midnight)
// anchors sample 0 to the rig's clock. Layout: docs/formats/wav.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facemo {

enum class SampleEncoding { kPcm16, kPcm24, kPcm32, kFloat32 };
const char* SampleEncodingName(SampleEncoding e);  // "pcm16", "pcm24", "pcm32", "float32"

struct BroadcastInfo {
  std::string description;           // up to 256 characters
  std::string originator;            // up to 32
  std::string originator_reference;  // up to 32
  std::string origination_date;      // "yyyy-mm-dd"
  std::string origination_time;      // "hh:mm:ss"
  uint64_t time_reference = 0;       // samples since midnight of sample 0
  std::string coding_history;
  bool operator==(const BroadcastInfo&) const = default;
};

struct Audio {
  int sample_rate_hz = 48000;
  int channels = 1;
  SampleEncoding encoding = SampleEncoding::kPcm16;
  // frame_count() * channels interleaved samples, full scale +-1. Integer PCM is held exactly:
  // float keeps 24 bits, so int16 and int24 samples round-trip bit for bit.
  std::vector<float> samples;
  std::optional<BroadcastInfo> bext;

  int64_t frame_count() const {
    return channels ? static_cast<int64_t>(samples.size()) / channels : 0;
  }
  double duration_s() const {
    return sample_rate_hz ? static_cast<double>(frame_count()) / sample_rate_hz : 0;
  }
};

struct AudioInfo {
  int sample_rate_hz = 0;
  int channels = 0;
  int64_t frame_count = 0;
  std::string format;  // libsndfile's name of the major format and encoding
  std::optional<SampleEncoding> encoding;
  std::optional<BroadcastInfo> bext;
};

// Any file libsndfile opens (WAV, BWF, FLAC, AIFF, ...). Throws facemo::Error naming the file.
Audio ReadAudio(const std::filesystem::path& path);
// The same from bytes in memory (libsndfile's virtual I/O); `name` stands for the file.
Audio ReadAudioBytes(std::span<const uint8_t> bytes, const std::string& name);
AudioInfo ReadAudioInfo(const std::filesystem::path& path);

// WAV (with a bext chunk when audio.bext is set), written atomically.
void WriteWav(const std::filesystem::path& path, const Audio& audio);

}  // namespace facemo
