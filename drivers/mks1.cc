#include "drivers/mks1.h"

extern "C" {
#include <libavutil/crc.h>
}

#include <cstring>
#include <iterator>

#include "core/error.h"

namespace facemo::drivers {

namespace {
constexpr TimecodeStandard kMks1Standards[] = {
    TimecodeStandard::k24, TimecodeStandard::k25, TimecodeStandard::k2997Drop,
    TimecodeStandard::k2997NonDrop, TimecodeStandard::k30};
}  // namespace

uint8_t Mks1TimecodeCode(std::optional<TimecodeStandard> standard) {
  for (uint8_t k = 0; standard && k < std::size(kMks1Standards); ++k)
    if (kMks1Standards[k] == *standard) return static_cast<uint8_t>(k + 1);
  return 0;
}

std::optional<TimecodeStandard> Mks1TimecodeStandard(uint8_t code) {
  if (code == 0 || code > std::size(kMks1Standards)) return std::nullopt;
  return kMks1Standards[code - 1];
}
namespace {

constexpr uint16_t kHello = 1, kDescribe = 2, kFrame = 3, kAudio = 4, kEvent = 5, kEnd = 6;
constexpr size_t kHeaderBytes = 16;

class Writer {
 public:
  template <typename T>
  void Put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the hosts facemo runs on are little-endian
    out.append(b, sizeof(T));
  }
  void Str(const std::string& s) {
    if (s.size() > 65535) throw Error("mks1: a string longer than 65535 bytes");
    Put<uint16_t>(static_cast<uint16_t>(s.size()));
    out += s;
  }
  std::string out;
};

class Reader {
 public:
  Reader(const char* p, size_t n, const std::string& where) : p_(p), n_(n), where_(where) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string Str() {
    const auto len = Get<uint16_t>();
    Need(len);
    std::string s(p_ + at_, len);
    at_ += len;
    return s;
  }
  // A count of items of `item_bytes` each that must fit in what is left.
  uint32_t Count(size_t item_bytes) {
    const auto n = Get<uint32_t>();
    if (item_bytes && n > (n_ - at_) / item_bytes)
      throw Error(where_ + ": a count of " + std::to_string(n) + " does not fit the message");
    return n;
  }
  void Need(size_t bytes) const {
    if (n_ - at_ < bytes) throw Error(where_ + ": the payload ends inside a field");
  }
  size_t left() const { return n_ - at_; }

 private:
  const char* p_;
  size_t n_;
  size_t at_ = 0;
  std::string where_;
};

}  // namespace

uint32_t Mks1Crc(const void* data, size_t bytes) {
  // zlib's CRC-32: reflected IEEE polynomial, initial and final value 0xFFFFFFFF.
  const AVCRC* table = av_crc_get_table(AV_CRC_32_IEEE_LE);
  return av_crc(table, 0xFFFFFFFFu, static_cast<const uint8_t*>(data), bytes) ^ 0xFFFFFFFFu;
}

std::string Mks1StreamHeader() {
  Writer w;
  w.out = "MKS1";
  w.Put<uint16_t>(1);
  w.Put<uint16_t>(0);
  return w.out;
}

std::string EncodeMks1(const Message& message, uint64_t sequence) {
  Writer p;
  uint16_t type = 0;
  std::visit(
      [&](const auto& m) {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, Hello>) {
          type = kHello;
          p.Put<double>(m.frame_rate_hz);
          p.Put<uint8_t>(m.timecode_standard);
          p.Put<uint8_t>(m.subframes_per_frame);
          p.Str(m.rig);
        } else if constexpr (std::is_same_v<T, Describe>) {
          type = kDescribe;
          p.Str(m.subject), p.Str(m.take), p.Str(m.sentence), p.Str(m.expression);
          p.Put<uint32_t>(static_cast<uint32_t>(m.labels.size()));
          for (const auto& l : m.labels) p.Str(l);
        } else if constexpr (std::is_same_v<T, Frame>) {
          type = kFrame;
          if (m.labelled.size() % 4 || m.unlabelled.size() % 3)
            throw Error("mks1: frame arrays must hold whole markers");
          p.Put<int64_t>(m.frame_number);
          p.Put<double>(m.capture_time_s);
          p.Put<double>(m.send_time_s);
          p.Put<int32_t>(m.timecode_frame);
          p.Put<uint8_t>(m.subframe);
          p.out.append(3, '\0');
          p.Put<uint32_t>(static_cast<uint32_t>(m.labelled.size() / 4));
          p.out.append(reinterpret_cast<const char*>(m.labelled.data()), m.labelled.size() * 4);
          p.Put<uint32_t>(static_cast<uint32_t>(m.unlabelled.size() / 3));
          p.out.append(reinterpret_cast<const char*>(m.unlabelled.data()), m.unlabelled.size() * 4);
        } else if constexpr (std::is_same_v<T, AudioChunk>) {
          type = kAudio;
          if (m.channels == 0 || m.samples.size() % m.channels)
            throw Error("mks1: audio must hold whole frames");
          p.Put<uint32_t>(m.sample_rate_hz);
          p.Put<uint16_t>(m.channels);
          p.Put<uint16_t>(0);
          p.Put<int64_t>(m.first_sample);
          p.Put<uint32_t>(static_cast<uint32_t>(m.samples.size() / m.channels));
          p.out.append(reinterpret_cast<const char*>(m.samples.data()), m.samples.size() * 2);
        } else if constexpr (std::is_same_v<T, StreamEvent>) {
          type = kEvent;
          p.Put<uint8_t>(m.kind);
          p.Put<int64_t>(m.frame_number);
          p.Str(m.label);
        } else {
          type = kEnd;
          p.Put<int64_t>(m.last_frame_number);
        }
      },
      message);
  if (p.out.size() > kMks1MaxPayload) throw Error("mks1: a message larger than 16 MiB");
  Writer h;
  h.Put<uint32_t>(static_cast<uint32_t>(p.out.size()));
  h.Put<uint16_t>(type);
  h.Put<uint16_t>(0);
  h.Put<uint64_t>(sequence);
  std::string out = h.out + p.out;
  Writer c;
  c.Put<uint32_t>(Mks1Crc(out.data(), out.size()));
  return out + c.out;
}

Mks1Decoder::Mks1Decoder(std::string source) : source_(std::move(source)) {}

void Mks1Decoder::Feed(const void* data, size_t bytes) {
  if (read_ > (1u << 20) && read_ * 2 > buffer_.size()) {  // drop what was parsed
    buffer_.erase(0, read_);
    read_ = 0;
  }
  buffer_.append(static_cast<const char*>(data), bytes);
}

std::optional<DecodedMessage> Mks1Decoder::Next() {
  for (;;) {
    if (!header_seen_) {
      if (pending() < 8) return std::nullopt;
      if (buffer_.compare(read_, 4, "MKS1") != 0)
        throw Error(source_ + ": not an mks1 stream (expected the magic MKS1 at byte 0)");
      uint16_t version;
      std::memcpy(&version, buffer_.data() + read_ + 4, 2);
      if (version != 1)
        throw Error(source_ + ": mks1 version " + std::to_string(version) +
                    " (this build reads version 1)");
      read_ += 8, consumed_ += 8, header_seen_ = true;
    }
    if (pending() < kHeaderBytes) return std::nullopt;
    const char* h = buffer_.data() + read_;
    uint32_t length;
    uint16_t type;
    uint64_t sequence;
    std::memcpy(&length, h, 4);
    std::memcpy(&type, h + 4, 2);
    std::memcpy(&sequence, h + 8, 8);
    const std::string where = source_ + ": message at byte " + std::to_string(consumed_) +
                              " (sequence " + std::to_string(sequence) + ")";
    if (length > kMks1MaxPayload)
      throw Error(where + ": payload length " + std::to_string(length) + " above the 16 MiB limit");
    if (pending() < kHeaderBytes + length + 4) return std::nullopt;
    uint32_t crc;
    std::memcpy(&crc, h + kHeaderBytes + length, 4);
    if (crc != Mks1Crc(h, kHeaderBytes + length)) throw Error(where + ": CRC mismatch");
    DecodedMessage d;
    d.sequence = sequence;
    d.offset = consumed_;
    d.bytes = kHeaderBytes + length + 4;
    read_ += d.bytes, consumed_ += d.bytes;
    Reader r(h + kHeaderBytes, length, where);
    switch (type) {
      case kHello: {
        Hello m;
        m.frame_rate_hz = r.Get<double>();
        m.timecode_standard = r.Get<uint8_t>();
        m.subframes_per_frame = r.Get<uint8_t>();
        m.rig = r.Str();
        if (!(m.frame_rate_hz > 0 && m.frame_rate_hz <= 100000) ||
            !(m.timecode_standard == 0 || Mks1TimecodeStandard(m.timecode_standard)) ||
            m.subframes_per_frame == 0)
          throw Error(where +
                      ": HELLO: expected a rate in (0, 100000] Hz, a known timecode "
                      "standard and subframes >= 1");
        d.message = m;
        return d;
      }
      case kDescribe: {
        Describe m;
        m.subject = r.Str(), m.take = r.Str(), m.sentence = r.Str(), m.expression = r.Str();
        const uint32_t n = r.Count(2);
        m.labels.reserve(n);
        for (uint32_t i = 0; i < n; ++i) m.labels.push_back(r.Str());
        describe_ = m;
        d.message = m;
        return d;
      }
      case kFrame: {
        if (!describe_) throw Error(where + ": FRAME before DESCRIBE");
        Frame m;
        m.frame_number = r.Get<int64_t>();
        m.capture_time_s = r.Get<double>();
        m.send_time_s = r.Get<double>();
        m.timecode_frame = r.Get<int32_t>();
        m.subframe = r.Get<uint8_t>();
        r.Need(3);
        r.Get<uint8_t>(), r.Get<uint8_t>(), r.Get<uint8_t>();
        const uint32_t n = r.Count(16);
        if (n != describe_->labels.size())
          throw Error(where + ": FRAME with " + std::to_string(n) +
                      " labelled markers, DESCRIBE named " +
                      std::to_string(describe_->labels.size()));
        m.labelled.resize(static_cast<size_t>(n) * 4);
        for (auto& v : m.labelled) v = r.Get<float>();
        const uint32_t u = r.Count(12);
        m.unlabelled.resize(static_cast<size_t>(u) * 3);
        for (auto& v : m.unlabelled) v = r.Get<float>();
        d.message = std::move(m);
        return d;
      }
      case kAudio: {
        AudioChunk m;
        m.sample_rate_hz = r.Get<uint32_t>();
        m.channels = r.Get<uint16_t>();
        r.Get<uint16_t>();
        m.first_sample = r.Get<int64_t>();
        if (m.channels == 0 || m.sample_rate_hz == 0)
          throw Error(where + ": AUDIO: expected channels >= 1 and a sample rate");
        const uint32_t n = r.Count(2u * m.channels);
        m.samples.resize(static_cast<size_t>(n) * m.channels);
        for (auto& v : m.samples) v = r.Get<int16_t>();
        d.message = std::move(m);
        return d;
      }
      case kEvent: {
        StreamEvent m;
        m.kind = r.Get<uint8_t>();
        m.frame_number = r.Get<int64_t>();
        m.label = r.Str();
        d.message = m;
        return d;
      }
      case kEnd: {
        End m;
        m.last_frame_number = r.Get<int64_t>();
        d.message = m;
        return d;
      }
      default:
        ++skipped_;  // a newer sender's message: skipped by its length
        continue;
    }
  }
}

}  // namespace facemo::drivers
