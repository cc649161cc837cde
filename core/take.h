// A take and its folder on disk (docs/formats/take-folder.md): take.json (manifest), take.c3d
// (markers, analog, events), take.wav (mocap-side audio, Broadcast WAV) and, where there is one,
// the reference video. A session is a folder of take folders.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/manifest.h"
#include "core/markers.h"
#include "core/wav.h"

namespace facemo {

struct Take {
  TakeManifest manifest;
  MarkerTrajectories markers;
  AnalogChannels analog;                       // empty when the rig sent none
  std::optional<Audio> audio;                  // take.wav
  std::optional<std::filesystem::path> video;  // absolute path of the reference video, if any
  // Further files of the take, already written into its folder: role -> file name (for example
  // "phones" -> "phones.lab"). Listed and checksummed in take.json like the others.
  std::map<std::string, std::string> attachments;
};

struct TakeReadOptions {
  bool verify_checksums = true;  // compare every listed file with its sha256 in take.json
  bool read_audio = true;
};

// Reads a take folder; errors name the folder, the file and the field.
Take ReadTakeFolder(const std::filesystem::path& folder, const TakeReadOptions& options = {});

// Writes take.c3d and take.wav (each atomically), then take.json last with their sizes and
// checksums: a folder whose take.json exists is complete. The video, if set, is referenced by
// file name and must already sit in the folder. Manifest frame fields are set from the markers.
void WriteTakeFolder(const std::filesystem::path& folder, Take& take);

// A stage's output take: the video and attachments of the take read from `source` are copied
// into `folder` (whose take.json must not exist yet: nothing is overwritten), then the take is
// written there as WriteTakeFolder does. `take` is the (modified) take read from `source`.
void WriteDerivedTakeFolder(const std::filesystem::path& source,
                            const std::filesystem::path& folder, Take& take);

// The take folders of a session folder (those holding take.json), sorted by name.
std::vector<std::filesystem::path> ListTakeFolders(const std::filesystem::path& session);

}  // namespace facemo
