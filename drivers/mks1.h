// mks1, facemo's marker-stream protocol (docs/formats/mks1.md): the messages, an encoder, and an
// incremental decoder that takes bytes as they arrive (from a socket or a .mks file) and yields
// whole, checked messages. Live capture, replay and the capture journal share it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/timecode.h"

namespace facemo::drivers {

inline constexpr uint32_t kMks1MaxPayload = 16u << 20;

// HELLO's timecode_standard: 0 none, 1 24, 2 25, 3 29.97 drop, 4 29.97 non-drop, 5 30 fps.
uint8_t Mks1TimecodeCode(std::optional<TimecodeStandard> standard);
std::optional<TimecodeStandard> Mks1TimecodeStandard(uint8_t code);  // nullopt: 0 or unknown

struct Hello {
  double frame_rate_hz = 0.0;
  uint8_t timecode_standard = 0;  // Mks1TimecodeCode
  uint8_t subframes_per_frame = 1;
  std::string rig;
};

struct Describe {
  std::string subject, take, sentence, expression;
  std::vector<std::string> labels;
};

// One frame as the rig sent it: a superset of what Vicon DataStream delivers per frame.
struct Frame {
  int64_t frame_number = 0;
  double capture_time_s = 0.0;  // rig clock
  double send_time_s = 0.0;     // rig clock
  double receive_time_s = 0.0;  // our clock (steady), set by the receiver; not on the wire
  int32_t timecode_frame = -1;  // frames since midnight in the HELLO standard; -1: none
  uint8_t subframe = 0;
  std::vector<float> labelled;    // n x 4: x, y, z (mm), residual (< 0: occluded)
  std::vector<float> unlabelled;  // m x 3
};

struct AudioChunk {
  uint32_t sample_rate_hz = 0;
  uint16_t channels = 1;
  int64_t first_sample = 0;
  std::vector<int16_t> samples;  // interleaved
};

struct StreamEvent {
  uint8_t kind = 2;  // 0 take start, 1 take stop, 2 mark, 3 other
  int64_t frame_number = 0;
  std::string label;
};

struct End {
  int64_t last_frame_number = 0;
};

using Message = std::variant<Hello, Describe, Frame, AudioChunk, StreamEvent, End>;

// Bytes of the stream header, and of one message with the given sequence number.
std::string Mks1StreamHeader();
std::string EncodeMks1(const Message& message, uint64_t sequence);
// The message CRC: CRC-32 (IEEE 802.3, as zlib) of header and payload.
uint32_t Mks1Crc(const void* data, size_t bytes);

struct DecodedMessage {
  Message message;
  uint64_t sequence = 0;
  uint64_t offset = 0;  // byte offset of the message in the stream
  uint64_t bytes = 0;   // its encoded size
};

// Feed() bytes in any pieces; Next() returns each complete message in order. A malformed stream
// (bad magic, CRC mismatch, impossible length or field) throws facemo::Error naming `source`,
// the byte offset and the sequence; the messages before it were all returned. Unknown message
// types are skipped (counted in skipped()).
class Mks1Decoder {
 public:
  explicit Mks1Decoder(std::string source);
  void Feed(const void* data, size_t bytes);
  std::optional<DecodedMessage> Next();
  // Bytes fed but not yet part of a complete message (a truncated tail at the end of a file).
  size_t pending() const { return buffer_.size() - read_; }
  uint64_t consumed() const { return consumed_; }
  int skipped() const { return skipped_; }
  const std::optional<Describe>& describe() const { return describe_; }

 private:
  std::string source_;
  std::string buffer_;
  size_t read_ = 0;
  uint64_t consumed_ = 0;  // stream offset of buffer_[read_]
  bool header_seen_ = false;
  int skipped_ = 0;
  std::optional<Describe> describe_;
};

}  // namespace facemo::drivers
