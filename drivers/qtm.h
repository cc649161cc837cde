// The Qualisys QTM real-time protocol (docs/formats/qtm-rt.md; Qualisys' public "QTM Real-time
// Server Protocol Documentation"), little-endian TCP (port 22223): packets, the data packet's
// components facemo uses (3D with residuals, 3D without labels with residuals, analog, timecode),
// a client source that turns a QTM stream into mks1 messages, and the pieces of a server
// (facemo-rig --protocol qtm).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/sources.h"

namespace facemo::drivers {

enum QtmPacketType : uint32_t {
  kQtmError = 0,
  kQtmCommand = 1,
  kQtmXml = 2,
  kQtmData = 3,
  kQtmNoMoreData = 4,
  kQtmC3dFile = 5,
  kQtmEvent = 6,
};

enum QtmComponent : uint32_t {
  kQtm3d = 1,
  kQtm3dNoLabels = 2,
  kQtmAnalog = 3,
  kQtm3dRes = 9,
  kQtm3dNoLabelsRes = 10,
  kQtmTimecode = 17,
};

enum QtmEvent : uint8_t {
  kQtmEventConnected = 1,
  kQtmEventCaptureStarted = 3,
  kQtmEventCaptureStopped = 4,
  kQtmEventRtFromFileStarted = 8,
  kQtmEventRtFromFileStopped = 9,
};

struct QtmPacket {
  uint32_t type = 0;
  std::string body;  // after the 8-byte header; strings include their terminating NUL
};

// Header (u32 size including the header, u32 type) + body.
std::string EncodeQtmPacket(uint32_t type, const std::string& body);
std::string QtmString(const std::string& text);  // text + NUL

// Incremental packet reader; throws facemo::Error naming `source` and the byte offset for a size
// below 8 or above 16 MiB.
class QtmReader {
 public:
  explicit QtmReader(std::string source) : source_(std::move(source)) {}
  void Feed(const void* data, size_t bytes);
  std::optional<QtmPacket> Next();

 private:
  std::string source_;
  std::string buffer_;
  size_t read_ = 0;
  uint64_t offset_ = 0;
};

struct QtmTimecode {
  int hours = 0, minutes = 0, seconds = 0, frames = 0, subframe = 0;
};

// One data packet with the components facemo reads.
struct QtmFrame {
  int64_t timestamp_us = 0;
  uint32_t frame_number = 0;
  std::vector<float> labelled;          // 3DRes: n x (x, y, z, residual); NaN position = not seen
  std::vector<float> unlabelled;        // 3DNoLabelsRes: m x (x, y, z, residual), ids dropped
  std::optional<QtmTimecode> timecode;  // the first SMPTE entry
  std::vector<float> analog;            // the first analog device's first channel
  uint32_t analog_first_sample = 0;
  bool has_analog = false;
  // The marker components to encode, in order (kQtm3d, kQtm3dRes, kQtm3dNoLabels,
  // kQtm3dNoLabelsRes); the variants without "Res" leave the residuals out.
  std::vector<uint32_t> point_components = {kQtm3dRes, kQtm3dNoLabelsRes};
};

std::string EncodeQtmData(const QtmFrame& frame);
// Throws facemo::Error (naming `where`) when a component's size or counts do not fit the packet.
QtmFrame DecodeQtmData(const std::string& body, const std::string& where);

// The XML QTM answers to "GetParameters SECTIONS" (General, 3D, Analog, All; empty: all), with
// every element Qualisys' SDK requires of General and The_3D (docs/formats/qtm-rt.md).
std::string QtmParametersXml(double frequency_hz, const std::vector<std::string>& labels,
                             int analog_rate_hz, const std::vector<std::string>& sections = {},
                             const std::string& calibration_time = "");
struct QtmParameters {
  double frequency_hz = 0;
  std::vector<std::string> labels;
  int analog_rate_hz = 0;
};
QtmParameters ParseQtmParameters(const std::string& xml, const std::string& where);

// "qtm://HOST:PORT" as a MarkerSource: the handshake (version 1.25), GetParameters, StreamFrames
// AllFrames 3DRes 3DNoLabelsRes Timecode Analog; the end of the take is QTM's "RT from file
// stopped" or "capture stopped" event, or a NoMoreData packet.
std::unique_ptr<MarkerSource> OpenQtmSource(const std::string& host, int port);

}  // namespace facemo::drivers
