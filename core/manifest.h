// take.json, the take manifest (docs/formats/take-json.md): what was recorded, by what, when,
// and the checksums of the take's files. Versioned; unknown fields are kept on a round trip.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/markers.h"
#include "core/timecode.h"

namespace facemo {

struct FileEntry {
  std::string path;  // relative to the take folder
  uint64_t bytes = 0;
  std::string sha256;  // lower-case hex
  bool operator==(const FileEntry&) const = default;
};

struct DeviceInfo {
  std::string kind;  // "marker-stream", "audio", "timecode", "pedal", "video", "simulator"
  std::string name;  // e.g. "Qualisys QTM 2023.1", "Tentacle Sync E"
  std::string serial;
  std::string details;
  bool operator==(const DeviceInfo&) const = default;
};

struct TakeManifest {
  static constexpr int kFormatVersion = 1;

  std::string take_id;  // unique within a session, e.g. "s012_happy"
  std::string subject;
  std::string sentence;     // transcript of what is spoken
  std::string expression;   // "neutral", "happy", "angry", "sad", ...
  std::string created_utc;  // ISO 8601
  std::string rig;          // the rig or simulator that produced the take
  std::vector<DeviceInfo> devices;

  double frame_rate_hz = 0.0;
  int64_t first_frame = 1;
  int64_t frame_count = 0;
  std::optional<Timecode> timecode;     // of the take's first frame
  std::vector<int64_t> dropped_frames;  // rig frame numbers that never arrived
  std::vector<Event> events;

  std::map<std::string, FileEntry> files;  // role ("markers", "audio", "video", ...) -> file

  nlohmann::json extra = nlohmann::json::object();  // fields of newer versions, kept as they were
};

nlohmann::json ManifestToJson(const TakeManifest& m);
// Throws facemo::Error naming `source`, the field and what was expected.
TakeManifest ManifestFromJson(const nlohmann::json& j, const std::string& source);
// take.json's text in memory; `name` stands for the file in messages.
TakeManifest ParseManifest(std::string_view text, const std::string& name);

TakeManifest ReadManifest(const std::filesystem::path& path);
void WriteManifest(const std::filesystem::path& path, const TakeManifest& m);  // atomic

}  // namespace facemo
