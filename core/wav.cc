#include "core/wav.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"

namespace facemo {
namespace {

struct SndFile {
  SNDFILE* handle = nullptr;
  ~SndFile() {
    if (handle) sf_close(handle);
  }
};

std::optional<SampleEncoding> EncodingOf(int format) {
  switch (format & SF_FORMAT_SUBMASK) {
    case SF_FORMAT_PCM_16:
      return SampleEncoding::kPcm16;
    case SF_FORMAT_PCM_24:
      return SampleEncoding::kPcm24;
    case SF_FORMAT_PCM_32:
      return SampleEncoding::kPcm32;
    case SF_FORMAT_FLOAT:
      return SampleEncoding::kFloat32;
    default:
      return std::nullopt;
  }
}

std::string FixedString(const char* s, size_t n) { return std::string(s, strnlen(s, n)); }

std::optional<BroadcastInfo> ReadBext(SNDFILE* f) {
  SF_BROADCAST_INFO_VAR(4096) bi;
  std::memset(&bi, 0, sizeof bi);
  if (sf_command(f, SFC_GET_BROADCAST_INFO, &bi, sizeof bi) != SF_TRUE) return std::nullopt;
  BroadcastInfo b;
  b.description = FixedString(bi.description, sizeof bi.description);
  b.originator = FixedString(bi.originator, sizeof bi.originator);
  b.originator_reference = FixedString(bi.originator_reference, sizeof bi.originator_reference);
  b.origination_date = FixedString(bi.origination_date, sizeof bi.origination_date);
  b.origination_time = FixedString(bi.origination_time, sizeof bi.origination_time);
  b.time_reference = (static_cast<uint64_t>(bi.time_reference_high) << 32) | bi.time_reference_low;
  b.coding_history = FixedString(
      bi.coding_history, std::min<size_t>(bi.coding_history_size, sizeof bi.coding_history));
  return b;
}

SNDFILE* OpenForRead(const std::filesystem::path& path, SF_INFO& info) {
  std::memset(&info, 0, sizeof info);
  SNDFILE* f = sf_open(path.c_str(), SFM_READ, &info);
  if (f == nullptr) {
    throw Error(path.string() + ": cannot read audio: " + sf_strerror(nullptr));
  }
  return f;
}

std::string FormatName(int format) {
  SF_FORMAT_INFO major{}, sub{};
  major.format = format & SF_FORMAT_TYPEMASK;
  sub.format = format & SF_FORMAT_SUBMASK;
  std::string out;
  if (sf_command(nullptr, SFC_GET_FORMAT_INFO, &major, sizeof major) == 0) out = major.name;
  if (sf_command(nullptr, SFC_GET_FORMAT_INFO, &sub, sizeof sub) == 0)
    out += std::string(", ") + sub.name;
  return out;
}

}  // namespace

const char* SampleEncodingName(SampleEncoding e) {
  switch (e) {
    case SampleEncoding::kPcm16:
      return "pcm16";
    case SampleEncoding::kPcm24:
      return "pcm24";
    case SampleEncoding::kPcm32:
      return "pcm32";
    case SampleEncoding::kFloat32:
      return "float32";
  }
  return "?";
}

AudioInfo ReadAudioInfo(const std::filesystem::path& path) {
  SF_INFO info;
  SndFile f{OpenForRead(path, info)};
  AudioInfo a;
  a.sample_rate_hz = info.samplerate;
  a.channels = info.channels;
  a.frame_count = info.frames;
  a.format = FormatName(info.format);
  a.encoding = EncodingOf(info.format);
  a.bext = ReadBext(f.handle);
  return a;
}

namespace {

// Bytes in memory as libsndfile's virtual file.
struct MemoryFile {
  std::span<const uint8_t> bytes;
  sf_count_t position = 0;
};
SF_VIRTUAL_IO MemoryIo() {
  SF_VIRTUAL_IO io{};
  io.get_filelen = [](void* user) -> sf_count_t {
    return static_cast<sf_count_t>(static_cast<MemoryFile*>(user)->bytes.size());
  };
  io.seek = [](sf_count_t offset, int whence, void* user) -> sf_count_t {
    auto* m = static_cast<MemoryFile*>(user);
    const sf_count_t size = static_cast<sf_count_t>(m->bytes.size());
    const sf_count_t base = whence == SEEK_CUR ? m->position : whence == SEEK_END ? size : 0;
    if (offset < -base || offset > size - base) return -1;
    m->position = base + offset;
    return m->position;
  };
  io.read = [](void* out, sf_count_t count, void* user) -> sf_count_t {
    auto* m = static_cast<MemoryFile*>(user);
    const sf_count_t size = static_cast<sf_count_t>(m->bytes.size());
    const sf_count_t n =
        std::clamp<sf_count_t>(size - m->position, 0, std::max<sf_count_t>(count, 0));
    if (n > 0) std::memcpy(out, m->bytes.data() + m->position, static_cast<size_t>(n));
    m->position += n;
    return n;
  };
  io.write = [](const void*, sf_count_t, void*) -> sf_count_t { return 0; };
  io.tell = [](void* user) -> sf_count_t { return static_cast<MemoryFile*>(user)->position; };
  return io;
}

// The samples of an open file, `name` standing for it in messages.
Audio ReadOpened(SNDFILE* handle, const SF_INFO& info, const std::string& name) {
  SndFile f{handle};
  Audio a;
  a.sample_rate_hz = info.samplerate;
  a.channels = info.channels;
  a.encoding = EncodingOf(info.format).value_or(SampleEncoding::kFloat32);
  a.bext = ReadBext(f.handle);
  if (info.channels <= 0 || info.channels > 1024) {
    ThrowFieldError(name, "channels", "1..1024", std::to_string(info.channels));
  }
  // The header's frame count is not trusted for the allocation: samples are appended chunk by
  // chunk as they decode, so memory is bounded by what the file really holds.
  const int64_t frames = info.frames;
  const size_t ch = static_cast<size_t>(info.channels);
  constexpr sf_count_t kChunk = 65536;
  const bool integer_pcm = a.encoding != SampleEncoding::kFloat32;
  // Buffers no larger than the header's count (a short file does not pay for a long chunk).
  const size_t chunk_values = static_cast<size_t>(std::clamp<int64_t>(frames, 0, kChunk)) * ch;
  std::vector<int> ibuf(integer_pcm ? chunk_values : 0);
  std::vector<float> fbuf(integer_pcm ? 0 : chunk_values);
  int64_t got = 0;
  size_t nonfinite = 0, first_nonfinite = 0;
  while (got < frames) {
    const sf_count_t want = std::min<sf_count_t>(frames - got, kChunk);
    const sf_count_t n = integer_pcm ? sf_readf_int(f.handle, ibuf.data(), want)
                                     : sf_readf_float(f.handle, fbuf.data(), want);
    if (n <= 0) break;
    const size_t values = static_cast<size_t>(n) * ch;
    if (integer_pcm) {
      // Left-justified int32 scaled by 2^-31: exact for 16- and 24-bit samples.
      for (size_t i = 0; i < values; ++i) {
        a.samples.push_back(static_cast<float>(ibuf[i] * (1.0 / 2147483648.0)));
      }
    } else {
      // A damaged float file can hold NaN or infinite samples: silence, said once below.
      for (size_t i = 0; i < values; ++i) {
        if (!std::isfinite(fbuf[i])) {
          if (nonfinite++ == 0) first_nonfinite = (a.samples.size() + i) / ch;
          fbuf[i] = 0.0f;
        }
      }
      a.samples.insert(a.samples.end(), fbuf.begin(), fbuf.begin() + static_cast<long>(values));
    }
    got += n;
  }
  if (nonfinite > 0) {
    LogWarning(name + ": " + std::to_string(nonfinite) +
               " non-finite (NaN or infinite) samples read as silence, the first in frame " +
               std::to_string(first_nonfinite));
  }
  if (got < frames) {
    throw Error(name + ": audio data: expected " + std::to_string(frames) +
                " sample frames, read " + std::to_string(got) + " (file truncated?)");
  }
  return a;
}

}  // namespace

Audio ReadAudio(const std::filesystem::path& path) {
  SF_INFO info;
  return ReadOpened(OpenForRead(path, info), info, path.string());
}

Audio ReadAudioBytes(std::span<const uint8_t> bytes, const std::string& name) {
  SF_INFO info;
  std::memset(&info, 0, sizeof info);
  MemoryFile file{bytes, 0};
  SF_VIRTUAL_IO io = MemoryIo();
  SNDFILE* handle = sf_open_virtual(&io, SFM_READ, &info, &file);
  if (handle == nullptr) throw Error(name + ": cannot read audio: " + sf_strerror(nullptr));
  return ReadOpened(handle, info, name);
}

void WriteWav(const std::filesystem::path& path, const Audio& audio) {
  if (audio.channels <= 0 || audio.samples.size() % static_cast<size_t>(audio.channels) != 0) {
    ThrowFieldError(path.string(), "samples",
                    "a whole number of frames of " + std::to_string(audio.channels) + " channels",
                    std::to_string(audio.samples.size()) + " samples");
  }
  if (audio.sample_rate_hz <= 0) {
    ThrowFieldError(path.string(), "sample_rate_hz", "> 0", std::to_string(audio.sample_rate_hz));
  }
  WriteAtomically(path, [&](const std::filesystem::path& temp) {
    SF_INFO info{};
    info.samplerate = audio.sample_rate_hz;
    info.channels = audio.channels;
    int sub = SF_FORMAT_PCM_16;
    switch (audio.encoding) {
      case SampleEncoding::kPcm16:
        sub = SF_FORMAT_PCM_16;
        break;
      case SampleEncoding::kPcm24:
        sub = SF_FORMAT_PCM_24;
        break;
      case SampleEncoding::kPcm32:
        sub = SF_FORMAT_PCM_32;
        break;
      case SampleEncoding::kFloat32:
        sub = SF_FORMAT_FLOAT;
        break;
    }
    info.format = SF_FORMAT_WAV | sub;
    SndFile f{sf_open(temp.c_str(), SFM_WRITE, &info)};
    if (f.handle == nullptr)
      throw Error(path.string() + ": cannot write WAV: " + sf_strerror(nullptr));
    if (audio.bext) {
      const BroadcastInfo& b = *audio.bext;
      SF_BROADCAST_INFO_VAR(4096) bi;
      std::memset(&bi, 0, sizeof bi);
      auto put = [](char* dst, size_t n, const std::string& s) {
        std::memcpy(dst, s.data(), std::min(n, s.size()));
      };
      put(bi.description, sizeof bi.description, b.description);
      put(bi.originator, sizeof bi.originator, b.originator);
      put(bi.originator_reference, sizeof bi.originator_reference, b.originator_reference);
      put(bi.origination_date, sizeof bi.origination_date, b.origination_date);
      put(bi.origination_time, sizeof bi.origination_time, b.origination_time);
      bi.time_reference_low = static_cast<uint32_t>(b.time_reference & 0xffffffffu);
      bi.time_reference_high = static_cast<uint32_t>(b.time_reference >> 32);
      bi.version = 1;
      const size_t hist = std::min(b.coding_history.size(), sizeof bi.coding_history);
      put(bi.coding_history, sizeof bi.coding_history, b.coding_history);
      bi.coding_history_size = static_cast<uint32_t>(hist);
      if (sf_command(f.handle, SFC_SET_BROADCAST_INFO, &bi, sizeof bi) != SF_TRUE) {
        throw Error(path.string() + ": cannot write the bext chunk: " + sf_strerror(f.handle));
      }
    }
    const sf_count_t frames = static_cast<sf_count_t>(audio.frame_count());
    sf_count_t written = 0;
    if (audio.encoding == SampleEncoding::kFloat32) {
      written = sf_writef_float(f.handle, audio.samples.data(), frames);
    } else {
      std::vector<int> buf;
      for (sf_count_t f0 = 0; f0 < frames; f0 += 65536) {
        const sf_count_t n = std::min<sf_count_t>(65536, frames - f0);
        buf.resize(static_cast<size_t>(n * audio.channels));
        for (size_t i = 0; i < buf.size(); ++i) {
          const double v = std::clamp<double>(
              audio.samples[static_cast<size_t>(f0 * audio.channels) + i], -1.0, 1.0);
          buf[i] = static_cast<int>(
              std::clamp(std::llround(v * 2147483648.0), -2147483648LL, 2147483647LL));
        }
        written += sf_writef_int(f.handle, buf.data(), n);
      }
    }
    if (written != frames) throw Error(path.string() + ": short write: " + sf_strerror(f.handle));
  });
}

}  // namespace facemo
