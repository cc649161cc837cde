#include "core/manifest.h"

#include "core/error.h"
#include "core/json_io.h"

namespace facemo {
namespace {
constexpr const char* kFormat = "facemo-take";
const char* const kKnownKeys[] = {"format",   "version",        "take_id",     "subject",
                                  "sentence", "expression",     "created_utc", "rig",
                                  "devices",  "frame_rate_hz",  "first_frame", "frame_count",
                                  "timecode", "dropped_frames", "events",      "files"};
}  // namespace

nlohmann::json ManifestToJson(const TakeManifest& m) {
  nlohmann::json j = m.extra.is_object() ? m.extra : nlohmann::json::object();
  j["format"] = kFormat;
  j["version"] = TakeManifest::kFormatVersion;
  j["take_id"] = m.take_id;
  j["subject"] = m.subject;
  j["sentence"] = m.sentence;
  j["expression"] = m.expression;
  j["created_utc"] = m.created_utc;
  j["rig"] = m.rig;
  j["devices"] = nlohmann::json::array();
  for (const auto& d : m.devices) {
    j["devices"].push_back(
        {{"kind", d.kind}, {"name", d.name}, {"serial", d.serial}, {"details", d.details}});
  }
  j["frame_rate_hz"] = m.frame_rate_hz;
  j["first_frame"] = m.first_frame;
  j["frame_count"] = m.frame_count;
  if (m.timecode) {
    j["timecode"] = {{"standard", TimecodeStandardName(m.timecode->standard)},
                     {"first_frame", m.timecode->ToString()},
                     {"subframes_per_frame", m.timecode->subframes_per_frame}};
  } else {
    j["timecode"] = nullptr;
  }
  j["dropped_frames"] = m.dropped_frames;
  j["events"] = nlohmann::json::array();
  for (const auto& e : m.events) {
    j["events"].push_back({{"kind", EventKindName(e.kind)},
                           {"time_s", e.time_s},
                           {"label", e.label},
                           {"context", e.context},
                           {"subject", e.subject},
                           {"description", e.description}});
  }
  j["files"] = nlohmann::json::object();
  for (const auto& [role, f] : m.files) {
    j["files"][role] = {{"path", f.path}, {"bytes", f.bytes}, {"sha256", f.sha256}};
  }
  return j;
}

TakeManifest ManifestFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonFields top(j, source);
  top.CheckVersion(kFormat, TakeManifest::kFormatVersion);
  TakeManifest m;
  m.take_id = top.String("take_id", "");
  m.subject = top.String("subject", "");
  m.sentence = top.String("sentence", "");
  m.expression = top.String("expression", "");
  m.created_utc = top.String("created_utc", "");
  m.rig = top.String("rig", "");
  if (top.Has("devices")) {
    const nlohmann::json& devices = top.Array("devices");
    for (size_t i = 0; i < devices.size(); ++i) {
      const JsonFields d(devices[i], source, "devices[" + std::to_string(i) + "].");
      m.devices.push_back({d.String("kind", ""), d.String("name", ""), d.String("serial", ""),
                           d.String("details", "")});
    }
  }
  m.frame_rate_hz = top.Number("frame_rate_hz");
  if (!(m.frame_rate_hz > 0)) top.Fail("frame_rate_hz", "a positive frame rate in Hz");
  m.first_frame = top.Integer("first_frame", 1);
  m.frame_count = top.Integer("frame_count");
  if (m.frame_count < 0) top.Fail("frame_count", "a frame count >= 0");
  if (top.Has("timecode")) {
    const JsonFields tc = top.Object("timecode");
    const std::string standard = tc.String("standard");
    const auto s = TimecodeStandardFromName(standard);
    if (!s) tc.Fail("standard", "one of 24, 25, 29.97df, 29.97ndf, 30");
    const int64_t spf = tc.Integer("subframes_per_frame", 1);
    if (spf < 1 || spf > 1000) tc.Fail("subframes_per_frame", "1..1000");
    m.timecode = WithContext(source + ": timecode.first_frame", [&] {
      return Timecode::Parse(tc.String("first_frame"), *s, static_cast<int>(spf));
    });
  }
  if (top.Has("dropped_frames")) {
    const nlohmann::json& dropped = top.Array("dropped_frames");
    for (size_t i = 0; i < dropped.size(); ++i) {
      if (!dropped[i].is_number_integer()) {
        ThrowFieldError(source, "dropped_frames[" + std::to_string(i) + "]", "a frame number",
                        dropped[i].dump());
      }
      m.dropped_frames.push_back(dropped[i].get<int64_t>());
    }
  }
  if (top.Has("events")) {
    const nlohmann::json& events = top.Array("events");
    for (size_t i = 0; i < events.size(); ++i) {
      const JsonFields e(events[i], source, "events[" + std::to_string(i) + "].");
      Event ev;
      ev.kind = EventKindFromName(e.String("kind", "other"));
      ev.time_s = e.Number("time_s");
      ev.label = e.String("label", "");
      ev.context = e.String("context", "");
      ev.subject = e.String("subject", "");
      ev.description = e.String("description", "");
      m.events.push_back(ev);
    }
  }
  if (top.Has("files")) {
    const JsonFields files = top.Object("files");
    for (const auto& [role, value] : files.json().items()) {
      const JsonFields f = files.Object(role);
      FileEntry entry;
      entry.path = f.String("path");
      if (entry.path.empty() || entry.path.find("..") != std::string::npos ||
          entry.path[0] == '/') {
        f.Fail("path", "a file name inside the take folder");
      }
      const int64_t bytes = f.Integer("bytes", 0);
      if (bytes < 0) f.Fail("bytes", "a size >= 0");
      entry.bytes = static_cast<uint64_t>(bytes);
      entry.sha256 = f.String("sha256", "");
      m.files[role] = entry;
    }
  }
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    for (const char* k : kKnownKeys) known = known || key == k;
    if (!known) m.extra[key] = value;
  }
  return m;
}

TakeManifest ReadManifest(const std::filesystem::path& path) {
  return WithJsonErrors(path, [&] { return ManifestFromJson(ReadJsonFile(path), path.string()); });
}

TakeManifest ParseManifest(std::string_view text, const std::string& name) {
  return WithJsonErrors(name, [&] { return ManifestFromJson(ParseJson(text, name), name); });
}

void WriteManifest(const std::filesystem::path& path, const TakeManifest& m) {
  WriteJsonFile(path, ManifestToJson(m));
}

}  // namespace facemo
