#include "core/take.h"

#include <algorithm>
#include <cmath>

#include "core/c3d.h"
#include "core/checksum.h"
#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"

namespace facemo {
namespace {

constexpr const char* kManifestName = "take.json";
constexpr const char* kMarkersName = "take.c3d";
constexpr const char* kAudioName = "take.wav";

FileEntry Describe(const std::filesystem::path& folder, const std::string& name) {
  const std::filesystem::path p = folder / name;
  return {name, static_cast<uint64_t>(std::filesystem::file_size(p)), Sha256OfFile(p)};
}

void Verify(const std::filesystem::path& folder, const std::string& role, const FileEntry& entry) {
  const std::filesystem::path p = folder / entry.path;
  std::error_code ec;
  const uintmax_t bytes = std::filesystem::file_size(p, ec);
  if (ec) throw Error(p.string() + ": listed in take.json as files." + role + " but missing");
  if (bytes != entry.bytes) {
    ThrowFieldError(p.string(), "size",
                    std::to_string(entry.bytes) + " bytes (take.json files." + role + ".bytes)",
                    std::to_string(bytes) + " bytes");
  }
  if (!entry.sha256.empty()) {
    const std::string sum = Sha256OfFile(p);
    if (sum != entry.sha256) {
      ThrowFieldError(p.string(), "sha256", entry.sha256 + " (take.json files." + role + ".sha256)",
                      sum);
    }
  }
}

// take.json's clean record (facemo-clean: one entry per gap or spike it filled, with its
// frames) against the samples the C3D's flags say were computed: when they disagree, the flags
// are not believed (the markers file was changed after clean wrote it) and every sample is read
// as measured, with a warning.
void CheckFlagsAgainstCleanRecord(const TakeManifest& manifest, const std::string& markers_name,
                                  C3dFile& c3d) {
  if (!manifest.extra.contains("clean") || !manifest.extra["clean"].is_object()) return;
  const nlohmann::json& gaps = manifest.extra["clean"].value("gaps", nlohmann::json());
  if (!gaps.is_array()) return;
  int64_t recorded = 0;
  for (const auto& g : gaps)  // gaps left unfilled (method "none") computed nothing
    if (g.is_object() && g.contains("frames") && g["frames"].is_number_integer() &&
        g.value("method", std::string()) != "none")
      recorded += g["frames"].get<int64_t>();
  constexpr uint8_t kComputed = kSampleFilled | kSampleInterpolated | kSampleSpike;
  auto computed = [](uint8_t f) { return (f & kComputed) != 0 && SampleHasPosition(f); };
  int64_t flagged = 0;
  for (uint8_t f : c3d.points.flags) flagged += computed(f);
  if (flagged == recorded) return;
  for (uint8_t& f : c3d.points.flags)
    if (computed(f)) f = 0;
  c3d.warnings.push_back("its provenance flags mark " + std::to_string(flagged) +
                         " samples computed where take.json's clean record filled " +
                         std::to_string(recorded) + " (" + markers_name +
                         " changed after facemo-clean wrote it?): every sample is read as "
                         "measured");
}

}  // namespace

Take ReadTakeFolder(const std::filesystem::path& folder, const TakeReadOptions& options) {
  return WithContext("reading take folder '" + folder.string() + "'", [&] {
    Take take;
    take.manifest = ReadManifest(folder / kManifestName);
    if (options.verify_checksums) {
      for (const auto& [role, entry] : take.manifest.files) Verify(folder, role, entry);
    }
    const auto markers_it = take.manifest.files.find("markers");
    const std::string markers_name =
        markers_it != take.manifest.files.end() ? markers_it->second.path : kMarkersName;
    C3dFile c3d = ReadC3d(folder / markers_name);
    CheckFlagsAgainstCleanRecord(take.manifest, markers_name, c3d);
    for (const auto& w : c3d.warnings) LogWarning((folder / markers_name).string() + ": " + w);
    take.markers = std::move(c3d.points);
    take.analog = DecodeAnalog(c3d);
    if (take.manifest.frame_rate_hz > 0 &&
        std::fabs(take.markers.rate_hz - take.manifest.frame_rate_hz) >
            1e-6 * take.manifest.frame_rate_hz) {
      ThrowFieldError(
          (folder / kManifestName).string(), "frame_rate_hz",
          FormatFixed(take.markers.rate_hz, 3) + " Hz (the rate of " + markers_name + ")",
          FormatFixed(take.manifest.frame_rate_hz, 3) + " Hz");
    }
    if (take.markers.frame_count != take.manifest.frame_count) {
      ThrowFieldError(
          (folder / kManifestName).string(), "frame_count",
          std::to_string(take.markers.frame_count) + " (the frames in " + markers_name + ")",
          std::to_string(take.manifest.frame_count));
    }
    if (options.read_audio) {
      const auto audio_it = take.manifest.files.find("audio");
      if (audio_it != take.manifest.files.end())
        take.audio = ReadAudio(folder / audio_it->second.path);
    }
    for (const auto& [role, entry] : take.manifest.files) {
      if (role != "markers" && role != "audio" && role != "video")
        take.attachments[role] = entry.path;
    }
    const auto video_it = take.manifest.files.find("video");
    if (video_it != take.manifest.files.end())
      take.video = std::filesystem::absolute(folder / video_it->second.path);
    return take;
  });
}

void WriteTakeFolder(const std::filesystem::path& folder, Take& take) {
  WithContext("writing take folder '" + folder.string() + "'", [&] {
    std::filesystem::create_directories(folder);
    TakeManifest& m = take.manifest;
    m.frame_rate_hz = take.markers.rate_hz;
    m.first_frame = take.markers.first_frame;
    m.frame_count = take.markers.frame_count;
    C3dFile c3d;
    c3d.points = take.markers;
    c3d.point_scale = -0.01;  // float data; residuals in units of 0.01 mm
    c3d.events = m.events;
    if (take.analog.channel_count() > 0) {
      const double ratio = take.analog.rate_hz / take.markers.rate_hz;
      const int spf = static_cast<int>(std::lround(ratio));
      if (spf < 1 || std::fabs(ratio - spf) > 1e-6 ||
          take.analog.sample_count != take.markers.frame_count * spf) {
        ThrowFieldError(folder.string(), "analog", "a whole number of samples per marker frame",
                        std::to_string(take.analog.rate_hz) + " Hz against " +
                            std::to_string(take.markers.rate_hz));
      }
      c3d.analog_channel_count = take.analog.channel_count();
      c3d.analog_samples_per_frame = spf;
      c3d.analog_raw = take.analog.values;  // written with scale 1, offset 0
      c3d.parameters.Set("ANALOG", C3dParameter::Strings("LABELS", take.analog.labels));
      c3d.parameters.Set("ANALOG", C3dParameter::Strings("UNITS", take.analog.units));
      c3d.parameters.Set("ANALOG", C3dParameter::Floats("GEN_SCALE", {1.0f}));
      c3d.parameters.Set(
          "ANALOG",
          C3dParameter::Floats("SCALE", std::vector<float>(take.analog.labels.size(), 1.0f)));
      c3d.parameters.Set(
          "ANALOG", C3dParameter::Int16s("OFFSET", std::vector<int>(take.analog.labels.size(), 0)));
    }
    if (!m.subject.empty()) {
      c3d.parameters.Set("SUBJECTS", C3dParameter::Int16s("USED", {1}));
      c3d.parameters.Set("SUBJECTS", C3dParameter::Strings("NAMES", {m.subject}));
    }
    WriteC3d(folder / kMarkersName, c3d);
    m.files["markers"] = Describe(folder, kMarkersName);
    if (take.audio) {
      WriteWav(folder / kAudioName, *take.audio);
      m.files["audio"] = Describe(folder, kAudioName);
    }
    if (take.video) {
      const std::string name = take.video->filename().string();
      if (!std::filesystem::exists(folder / name)) {
        throw Error((folder / name).string() + ": the reference video must be in the take folder");
      }
      m.files["video"] = Describe(folder, name);
    }
    for (const auto& [role, name] : take.attachments) {
      if (!std::filesystem::exists(folder / name)) {
        throw Error((folder / name).string() + ": attachment '" + role +
                    "' must be in the take folder");
      }
      m.files[role] = Describe(folder, name);
    }
    WriteManifest(folder / kManifestName, m);
  });
}

void WriteDerivedTakeFolder(const std::filesystem::path& source,
                            const std::filesystem::path& folder, Take& take) {
  if (std::filesystem::exists(folder / kManifestName)) {
    throw Error(folder.string() + ": already holds a take; nothing is overwritten");
  }
  std::filesystem::create_directories(folder);
  if (take.video) {
    const std::filesystem::path copy = folder / take.video->filename();
    std::filesystem::copy_file(*take.video, copy,
                               std::filesystem::copy_options::overwrite_existing);
    take.video = copy;
  }
  for (const auto& [role, name] : take.attachments) {
    if (std::filesystem::exists(source / name) && !std::filesystem::exists(folder / name)) {
      std::filesystem::copy_file(source / name, folder / name);
    }
  }
  take.manifest.files.clear();
  WriteTakeFolder(folder, take);
}

std::vector<std::filesystem::path> ListTakeFolders(const std::filesystem::path& session) {
  std::vector<std::filesystem::path> out;
  for (const auto& entry : std::filesystem::directory_iterator(session)) {
    if (entry.is_directory() && std::filesystem::exists(entry.path() / kManifestName))
      out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace facemo
