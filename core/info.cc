#include "core/info.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "core/c3d.h"
#include "core/error.h"
#include "core/face_model.h"
#include "core/json_io.h"
#include "core/labels.h"
#include "core/media.h"
#include "core/phonesets.h"
#include "core/take.h"
#include "core/textgrid.h"
#include "core/trc.h"
#include "core/wav.h"

namespace facemo {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

nlohmann::json MarkerSummary(const MarkerTrajectories& m) {
  nlohmann::json j;
  j["markers"] = m.marker_count();
  j["labels"] = m.labels;
  j["frames"] = m.frame_count;
  j["first_frame"] = m.first_frame;
  j["last_frame"] = m.first_frame + m.frame_count - 1;
  j["rate_hz"] = m.rate_hz;
  j["duration_s"] = m.rate_hz > 0 ? static_cast<double>(m.frame_count) / m.rate_hz : 0.0;
  j["gap_fraction"] = m.GapFraction();
  size_t filled = 0;
  for (uint8_t f : m.flags) filled += (f & (kSampleFilled | kSampleInterpolated)) ? 1 : 0;
  j["filled_samples"] = filled;
  return j;
}

nlohmann::json EventsJson(const std::vector<Event>& events) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& e : events) {
    a.push_back({{"kind", EventKindName(e.kind)},
                 {"time_s", e.time_s},
                 {"label", e.label},
                 {"context", e.context}});
  }
  return a;
}

nlohmann::json DescribeC3d(const std::filesystem::path& path) {
  const C3dFile f = ReadC3d(path);
  nlohmann::json j = MarkerSummary(f.points);
  j["kind"] = "c3d";
  j["processor"] = C3dProcessorName(f.processor);
  j["data"] = f.point_scale < 0 ? "float" : "int16";
  j["point_scale"] = f.point_scale;
  const AnalogChannels a = DecodeAnalog(f);
  j["analog"] = {{"channels", a.channel_count()},
                 {"rate_hz", a.rate_hz},
                 {"samples", a.sample_count},
                 {"labels", a.labels}};
  j["events"] = EventsJson(f.events);
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& g : f.parameters.groups) {
    nlohmann::json names = nlohmann::json::array();
    for (const auto& p : g.parameters) names.push_back(p.name);
    groups.push_back({{"name", g.name}, {"parameters", names}});
  }
  j["parameter_groups"] = groups;
  j["warnings"] = f.warnings;
  return j;
}

nlohmann::json DescribeTrc(const std::filesystem::path& path) {
  nlohmann::json j = MarkerSummary(ReadTrc(path));
  j["kind"] = "trc";
  return j;
}

nlohmann::json DescribeAudio(const std::filesystem::path& path) {
  const AudioInfo a = ReadAudioInfo(path);
  nlohmann::json j;
  j["kind"] = "audio";
  j["format"] = a.format;
  j["sample_rate_hz"] = a.sample_rate_hz;
  j["channels"] = a.channels;
  j["frames"] = a.frame_count;
  j["duration_s"] = a.sample_rate_hz ? static_cast<double>(a.frame_count) / a.sample_rate_hz : 0.0;
  if (a.bext) {
    j["bext"] = {
        {"time_reference", a.bext->time_reference},
        {"time_reference_s",
         a.sample_rate_hz ? static_cast<double>(a.bext->time_reference) / a.sample_rate_hz : 0.0},
        {"originator", a.bext->originator},
        {"description", a.bext->description},
        {"origination", a.bext->origination_date + " " + a.bext->origination_time}};
  }
  return j;
}

nlohmann::json DescribeTake(const std::filesystem::path& folder) {
  const Take t = ReadTakeFolder(folder, {.verify_checksums = true, .read_audio = false});
  const TakeManifest& m = t.manifest;
  nlohmann::json j = MarkerSummary(t.markers);
  j["kind"] = "take";
  j["take_id"] = m.take_id;
  j["subject"] = m.subject;
  j["sentence"] = m.sentence;
  j["expression"] = m.expression;
  j["rig"] = m.rig;
  j["timecode"] = m.timecode ? m.timecode->ToString() : "";
  j["dropped_frames"] = m.dropped_frames.size();
  j["events"] = EventsJson(m.events);
  j["checksums"] = "verified";
  nlohmann::json files = nlohmann::json::object();
  for (const auto& [role, f] : m.files) files[role] = {{"path", f.path}, {"bytes", f.bytes}};
  j["files"] = files;
  j["analog"] = {{"channels", t.analog.channel_count()}, {"rate_hz", t.analog.rate_hz}};
  if (auto it = m.files.find("audio"); it != m.files.end())
    j["audio"] = DescribeAudio(folder / it->second.path);
  return j;
}

// Label items as [start_s, end_s, label] rows.
nlohmann::json LabelRows(const std::vector<TimedLabel>& items) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& l : items) rows.push_back({l.start_s, l.end_s, l.label});
  return rows;
}

nlohmann::json DescribeTextGrid(const std::filesystem::path& path) {
  const TextGrid g = ReadTextGrid(path);
  nlohmann::json tiers = nlohmann::json::array();
  for (const auto& t : g.tiers) {
    tiers.push_back({{"name", t.name},
                     {"class", t.interval ? "IntervalTier" : "TextTier"},
                     {"items", t.items.size()},
                     {"intervals", LabelRows(t.items)}});
  }
  return {{"kind", "textgrid"}, {"xmin_s", g.xmin_s}, {"xmax_s", g.xmax_s}, {"tiers", tiers}};
}

// A label file ("start end label" lines: phones.lab, words.lab, the EMA corpora's labels).
nlohmann::json DescribeLabels(const std::filesystem::path& path) {
  const std::vector<TimedLabel> items = ReadLabelFile(path);
  std::set<std::string> distinct;
  size_t pauses = 0;
  for (const auto& l : items) {
    distinct.insert(l.label);
    pauses += IsPauseLabel(l.label);
  }
  return {{"kind", "labels"},
          {"items", items.size()},
          {"pauses", pauses},
          {"distinct_labels", distinct.size()},
          {"start_s", items.empty() ? 0.0 : items.front().start_s},
          {"end_s", items.empty() ? 0.0 : items.back().end_s},
          {"intervals", LabelRows(items)}};
}

// Any container FFmpeg reads: its streams, duration and timecode.
nlohmann::json DescribeMedia(const std::filesystem::path& path) {
  const MediaInfo m = ProbeMedia(path);
  nlohmann::json streams = nlohmann::json::array();
  for (const auto& s : m.streams) {
    nlohmann::json j = {{"index", s.index}, {"type", s.type}, {"codec", s.codec}};
    if (s.type == "video") {
      j["width"] = s.width;
      j["height"] = s.height;
      j["frame_rate"] = s.frame_rate;
    } else if (s.type == "audio") {
      j["sample_rate_hz"] = s.sample_rate_hz;
      j["channels"] = s.channels;
    }
    j["duration_s"] = s.duration_s;
    streams.push_back(std::move(j));
  }
  nlohmann::json j = {{"kind", "media"},   {"container", m.container}, {"duration_s", m.duration_s},
                      {"bytes", m.bytes},  {"audio", m.HasAudio()},    {"video", m.HasVideo()},
                      {"streams", streams}};
  if (m.timecode) {
    j["timecode"] = {{"source", m.timecode->source},
                     {"label", m.timecode->label},
                     {"frame_rate", m.timecode->frame_rate},
                     {"audio_start_s", m.timecode->audio_start_s}};
  }
  return j;
}

// A glTF face: its morphable meshes (vertices, triangles, targets, marked vertices) and animations.
nlohmann::json DescribeFace(const std::filesystem::path& path) {
  const FaceModel face = FaceModel::Load(path);
  nlohmann::json meshes = nlohmann::json::array();
  for (const auto& name : face.morph_meshes()) {
    const FaceMeshGeometry g = face.Geometry(name);
    meshes.push_back(
        {{"name", name},
         {"vertices", g.rest.rows()},
         {"triangles", g.triangles.size()},
         {"targets", std::vector<std::string>(
                         g.target_names.begin(),
                         g.target_names.begin() + static_cast<std::ptrdiff_t>(g.own_targets))},
         {"marker_vertices", face.MarkerVertices(name).size()},
         {"marker_vertex_table", face.MarkerVertices(name)}});
  }
  nlohmann::json expressions = nlohmann::json::array();
  for (const auto& e : face.expressions()) {
    nlohmann::json binds = nlohmann::json::array();
    for (const auto& b : e.binds) binds.push_back({b.mesh, b.target, b.weight});
    expressions.push_back({{"name", e.name}, {"binds", binds}, {"binary", e.binary}});
  }
  return {{"kind", "face"},
          {"meshes", meshes},
          {"targets", face.target_names().size()},
          {"animations", face.animation_count()},
          {"animation_names", face.animation_names()},
          {"skins", face.skin_count()},
          {"extensions_used", face.extensions_used()},
          {"extensions_required", face.extensions_required()},
          {"extensions_decoded", face.decompressed_extensions()},
          {"expressions", expressions},
          {"expressions_source", face.expressions_source()},
          {"still_targets", face.StillTargets()}};
}

bool IsMediaExtension(const std::string& ext) {
  static const char* const kMedia[] = {".mp4", ".mov", ".m4v",  ".mkv", ".webm", ".avi",
                                       ".mxf", ".mts", ".m2ts", ".mpg", ".mp3",  ".m4a",
                                       ".aac", ".ogg", ".opus", ".wma", ".ac3"};
  return std::find(std::begin(kMedia), std::end(kMedia), ext) != std::end(kMedia);
}

// Our JSON files describe themselves by "format": summarise the ones a user looks at.
nlohmann::json DescribeJson(const std::filesystem::path& path) {
  const nlohmann::json j = ReadJsonFile(path);
  const std::string format = j.is_object() && j.contains("format") && j["format"].is_string()
                                 ? j["format"].get<std::string>()
                                 : "";
  if (format == "facemo-take") return DescribeTake(path.parent_path());
  nlohmann::json out;
  out["kind"] = "json";
  out["format"] = format.empty() ? "unknown" : format;
  out["version"] = j.is_object() && j.contains("version") ? j["version"] : nlohmann::json(nullptr);
  nlohmann::json fields = nlohmann::json::object();
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      if (value.is_primitive()) {
        fields[key] = value;
      } else if (value.is_array()) {
        fields[key] = std::to_string(value.size()) + " entries";
      } else if (value.is_object()) {
        // One level down: a model's "pca": {"explained": ..}; large maps are counted.
        int primitives = 0;
        for (const auto& [k, v] : value.items()) primitives += v.is_primitive();
        if (primitives == 0 || value.size() > 12) {
          fields[key] = std::to_string(value.size()) + " entries";
        } else {
          for (const auto& [k, v] : value.items()) {
            if (v.is_primitive()) fields[key + "." + k] = v;
          }
        }
      }
    }
  }
  out["fields"] = fields;
  return out;
}

nlohmann::json DescribeSession(const std::filesystem::path& folder) {
  nlohmann::json j;
  j["kind"] = "session";
  nlohmann::json takes = nlohmann::json::array();
  for (const auto& take : ListTakeFolders(folder)) {
    const TakeManifest m = ReadManifest(take / "take.json");
    takes.push_back({{"take", take.filename().string()},
                     {"expression", m.expression},
                     {"frames", m.frame_count},
                     {"rate_hz", m.frame_rate_hz},
                     {"sentence", m.sentence}});
  }
  if (takes.empty()) {
    throw Error(folder.string() +
                ": expected a take folder (take.json) or a session folder of take "
                "folders, found neither");
  }
  j["takes"] = takes;
  return j;
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string LabelList(const nlohmann::json& labels) {
  std::string out;
  const size_t shown = std::min<size_t>(labels.size(), 12);
  for (size_t i = 0; i < shown; ++i) out += (i ? ", " : "") + labels[i].get<std::string>();
  if (labels.size() > shown) out += ", ... (" + std::to_string(labels.size() - shown) + " more)";
  return out;
}

void FormatMarkers(const nlohmann::json& j, std::ostringstream& o) {
  o << "  markers      " << j["markers"].get<int>() << ": " << LabelList(j["labels"]) << "\n";
  o << "  frames       " << j["frames"].get<int64_t>() << " (" << j["first_frame"].get<int64_t>()
    << ".." << j["last_frame"].get<int64_t>() << ") at " << Fixed(j["rate_hz"].get<double>(), 3)
    << " Hz, " << Fixed(j["duration_s"].get<double>(), 3) << " s\n";
  o << "  gaps         " << Fixed(100.0 * j["gap_fraction"].get<double>(), 2) << " % of samples; "
    << j["filled_samples"].get<size_t>() << " filled\n";
}

void FormatEvents(const nlohmann::json& events, std::ostringstream& o) {
  o << "  events       " << events.size() << "\n";
  for (const auto& e : events) {
    o << "    " << Fixed(e["time_s"].get<double>(), 3) << " s  " << e["kind"].get<std::string>()
      << "  " << e["context"].get<std::string>() << " " << e["label"].get<std::string>() << "\n";
  }
}

// Label rows, one a line: "    0.120  0.260  HH".
void FormatIntervals(const nlohmann::json& rows, std::ostringstream& o) {
  for (const auto& r : rows) {
    o << "    " << Fixed(r[0].get<double>(), 3) << "  " << Fixed(r[1].get<double>(), 3) << "  "
      << r[2].get<std::string>() << "\n";
  }
}

void FormatAudio(const nlohmann::json& j, std::ostringstream& o, const std::string& indent) {
  o << indent << "format       " << j["format"].get<std::string>() << "\n";
  o << indent << "audio        " << j["channels"].get<int>() << " ch at "
    << j["sample_rate_hz"].get<int>() << " Hz, " << j["frames"].get<int64_t>() << " frames, "
    << Fixed(j["duration_s"].get<double>(), 3) << " s\n";
  if (j.contains("bext")) {
    o << indent << "bext         time reference " << j["bext"]["time_reference"].get<uint64_t>()
      << " samples (" << Fixed(j["bext"]["time_reference_s"].get<double>(), 6)
      << " s after midnight)\n";
  }
}

}  // namespace

nlohmann::json DescribePath(const std::filesystem::path& path) {
  nlohmann::json j;
  if (std::filesystem::is_directory(path)) {
    j = std::filesystem::exists(path / "take.json") ? DescribeTake(path) : DescribeSession(path);
  } else {
    if (!std::filesystem::exists(path)) throw Error(path.string() + ": no such file or folder");
    const std::string ext = Lower(path.extension().string());
    if (ext == ".c3d") {
      j = DescribeC3d(path);
    } else if (ext == ".trc") {
      j = DescribeTrc(path);
    } else if (ext == ".wav" || ext == ".bwf" || ext == ".flac" || ext == ".aif" ||
               ext == ".aiff") {
      j = DescribeAudio(path);
    } else if (ext == ".json") {
      j = DescribeJson(path);
    } else if (ext == ".textgrid") {
      j = DescribeTextGrid(path);
    } else if (ext == ".lab") {
      j = DescribeLabels(path);
    } else if (ext == ".glb" || ext == ".gltf" || ext == ".vrm") {
      j = DescribeFace(path);
    } else if (IsMediaExtension(ext)) {
      j = DescribeMedia(path);
    } else {
      throw Error(
          path.string() +
          ": file kind: expected .c3d, .trc, .wav/.bwf/.flac/.aiff, .json, .TextGrid, "
          ".lab, .glb/.gltf, a media file FFmpeg reads (.mp4, .mov, .mkv, .mxf, .mp3, ...), a take "
          "folder or a session folder, found '" +
          ext + "'");
    }
  }
  j["path"] = path.string();
  return j;
}

namespace {

void FormatC3dInfo(const nlohmann::json& j, std::ostringstream& o) {
  o << "  encoding     " << j["processor"].get<std::string>() << ", "
    << j["data"].get<std::string>() << " (POINT:SCALE " << j["point_scale"].get<double>() << ")\n";
  FormatMarkers(j, o);
  const auto& a = j["analog"];
  o << "  analog       " << a["channels"].get<int>() << " channels";
  if (a["channels"].get<int>() > 0) {
    o << " at " << Fixed(a["rate_hz"].get<double>(), 2) << " Hz, " << a["samples"].get<int64_t>()
      << " samples: " << LabelList(a["labels"]);
  }
  o << "\n";
  FormatEvents(j["events"], o);
  o << "  parameters   ";
  for (size_t i = 0; i < j["parameter_groups"].size(); ++i) {
    const auto& g = j["parameter_groups"][i];
    o << (i ? ", " : "") << g["name"].get<std::string>() << "(" << g["parameters"].size() << ")";
  }
  o << "\n";
  for (const auto& w : j["warnings"]) o << "  warning      " << w.get<std::string>() << "\n";
}

void FormatTrcInfo(const nlohmann::json& j, std::ostringstream& o) { FormatMarkers(j, o); }

void FormatAudioFileInfo(const nlohmann::json& j, std::ostringstream& o) {
  FormatAudio(j, o, "  ");
}

void FormatTakeFolderInfo(const nlohmann::json& j, std::ostringstream& o) {
  // A field the take does not have reads "-", not a blank a reader could take for a gap.
  auto text = [&](const char* key) {
    const std::string v = j[key].get<std::string>();
    return v.empty() ? std::string("-") : v;
  };
  o << "  take         " << text("take_id") << "  subject " << text("subject") << "  expression "
    << text("expression") << "\n";
  o << "  sentence     " << text("sentence") << "\n";
  o << "  rig          " << text("rig") << "  timecode " << text("timecode") << "  dropped frames "
    << j["dropped_frames"].get<size_t>() << "\n";
  FormatMarkers(j, o);
  FormatEvents(j["events"], o);
  if (j.contains("audio")) FormatAudio(j["audio"], o, "  ");
  o << "  files        ";
  bool first = true;
  for (const auto& [role, f] : j["files"].items()) {
    o << (first ? "" : ", ") << role << "=" << f["path"].get<std::string>();
    first = false;
  }
  o << "  (checksums " << j["checksums"].get<std::string>() << ")\n";
}

void FormatTextGridInfo(const nlohmann::json& j, bool verbose, std::ostringstream& o) {
  o << "  span         " << Fixed(j["xmin_s"].get<double>(), 3) << " .. "
    << Fixed(j["xmax_s"].get<double>(), 3) << " s\n";
  for (const auto& t : j["tiers"]) {
    o << "  tier         " << t["name"].get<std::string>() << " (" << t["class"].get<std::string>()
      << "): " << t["items"].get<size_t>() << " items\n";
    if (verbose && t.contains("intervals")) FormatIntervals(t["intervals"], o);
  }
}

void FormatFaceInfo(const nlohmann::json& j, bool verbose, std::ostringstream& o) {
  o << "  face         " << j["targets"].get<size_t>() << " morph targets in " << j["meshes"].size()
    << " meshes, " << j["skins"].get<int>() << " skins, " << j["animations"].get<int>()
    << " animations";
  std::string names;
  for (const auto& a : j["animation_names"])
    names +=
        (names.empty() ? "" : ", ") + (a.get<std::string>().empty() ? "-" : a.get<std::string>());
  o << (names.empty() ? "" : " (" + names + ")") << "\n";
  std::string used;
  for (const auto& e : j.value("extensions_decoded", nlohmann::json::array()))
    used += (used.empty() ? "" : ", ") + e.get<std::string>() + " (decoded)";
  for (const auto& e : j["extensions_used"])
    used += (used.empty() ? "" : ", ") + e.get<std::string>();
  o << "  extensions   " << (used.empty() ? "-" : used) << "\n";
  if (const auto still = j.value("still_targets", nlohmann::json::array()); !still.empty()) {
    std::string list;
    for (const auto& t : still) list += (list.empty() ? "" : ", ") + t.get<std::string>();
    o << "  still        " << still.size() << " targets move no vertex (exported empty): " << list
      << "\n";
  }
  for (const auto& m : j["meshes"]) {
    o << "  mesh         " << m["name"].get<std::string>() << ": " << m["vertices"].get<int64_t>()
      << " vertices, " << m["triangles"].get<size_t>() << " triangles, " << m["targets"].size()
      << " targets, " << m["marker_vertices"].get<size_t>() << " marked vertices\n";
    if (verbose) {
      o << "    targets:";
      for (const auto& t : m["targets"]) o << " " << t.get<std::string>();
      o << "\n";
      if (!m["marker_vertex_table"].empty()) {
        o << "    marker vertices:";
        for (const auto& [label, v] : m["marker_vertex_table"].items())
          o << " " << label << "=" << v.get<int>();
        o << "\n";
      }
    }
  }
  const auto& expressions = j.value("expressions", nlohmann::json::array());
  if (!expressions.empty()) {
    std::string list;
    for (const auto& e : expressions)
      list += (list.empty() ? "" : ", ") + e["name"].get<std::string>() + " (" +
              std::to_string(e["binds"].size()) + ")";
    o << "  expressions  " << j["expressions_source"].get<std::string>() << ", "
      << expressions.size() << " (binds): " << list << "\n";
  }
}

void FormatLabelsInfo(const nlohmann::json& j, bool verbose, std::ostringstream& o) {
  o << "  labels       " << j["items"].get<size_t>() << " (" << j["distinct_labels"].get<size_t>()
    << " distinct, " << j["pauses"].get<size_t>() << " pauses), "
    << Fixed(j["start_s"].get<double>(), 3) << " .. " << Fixed(j["end_s"].get<double>(), 3)
    << " s\n";
  if (verbose) FormatIntervals(j["intervals"], o);
}

void FormatMediaInfo(const nlohmann::json& j, std::ostringstream& o) {
  o << "  container    " << j["container"].get<std::string>() << ", "
    << Fixed(j["duration_s"].get<double>(), 3) << " s, " << j["bytes"].get<int64_t>()
    << " bytes; audio " << (j["audio"].get<bool>() ? "yes" : "none") << ", video "
    << (j["video"].get<bool>() ? "yes" : "none") << "\n";
  for (const auto& s : j["streams"]) {
    o << "  stream " << s["index"].get<int>() << "     " << s["type"].get<std::string>() << " "
      << s["codec"].get<std::string>();
    if (s["type"] == "video")
      o << ", " << s["width"].get<int>() << " x " << s["height"].get<int>() << ", "
        << Fixed(s["frame_rate"].get<double>(), 3) << " fps";
    if (s["type"] == "audio")
      o << ", " << s["channels"].get<int>() << " ch at " << s["sample_rate_hz"].get<int>() << " Hz";
    o << "\n";
  }
  o << "  timecode     ";
  if (j.contains("timecode")) {
    const auto& t = j["timecode"];
    o << (t["label"].get<std::string>().empty() ? "-" : t["label"].get<std::string>()) << " ("
      << t["source"].get<std::string>() << "): audio starts "
      << Fixed(t["audio_start_s"].get<double>(), 3) << " s after midnight\n";
  } else {
    o << "-\n";
  }
}

void FormatJsonFileInfo(const nlohmann::json& j, std::ostringstream& o) {
  o << "  format       " << j["format"].get<std::string>() << " version " << j["version"].dump()
    << "\n";
  for (const auto& [key, value] : j["fields"].items()) {
    if (key == "format" || key == "version") continue;
    char label[32];
    std::snprintf(label, sizeof label, "  %-18s ", key.c_str());
    std::string text = value.is_string() ? value.get<std::string>() : value.dump();
    if (const size_t nl = text.find('\n'); nl != std::string::npos) {
      text = text.substr(0, nl) + " ...";  // a text block (a table): its first line
    }
    o << label << text << "\n";
  }
}

void FormatSessionInfo(const nlohmann::json& j, std::ostringstream& o) {
  o << "  takes        " << j["takes"].size() << "\n";
  for (const auto& t : j["takes"]) {
    o << "    " << t["take"].get<std::string>() << "  " << t["expression"].get<std::string>()
      << "  " << t["frames"].get<int64_t>() << " frames  " << t["sentence"].get<std::string>()
      << "\n";
  }
}

}  // namespace

std::string FormatInfo(const nlohmann::json& j, bool verbose) {
  std::ostringstream o;
  const std::string kind = j["kind"];
  o << j["path"].get<std::string>() << "  (" << kind << ")\n";
  if (kind == "c3d") {
    FormatC3dInfo(j, o);
  } else if (kind == "trc") {
    FormatTrcInfo(j, o);
  } else if (kind == "audio") {
    FormatAudioFileInfo(j, o);
  } else if (kind == "take") {
    FormatTakeFolderInfo(j, o);
  } else if (kind == "textgrid") {
    FormatTextGridInfo(j, verbose, o);
  } else if (kind == "face") {
    FormatFaceInfo(j, verbose, o);
  } else if (kind == "labels") {
    FormatLabelsInfo(j, verbose, o);
  } else if (kind == "media") {
    FormatMediaInfo(j, o);
  } else if (kind == "json") {
    FormatJsonFileInfo(j, o);
  } else if (kind == "session") {
    FormatSessionInfo(j, o);
  }
  return o.str();
}

}  // namespace facemo
