// facemo-info: the technician's first look at a file. Describes C3D, TRC, WAV (any audio
// libsndfile reads), media files (any container FFmpeg reads), label files and TextGrids, our
// JSON files, take folders and session folders as JSON; FormatInfo renders it for people.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace facemo {

// {"path":..., "kind":"c3d"|"trc"|"audio"|"take"|"session", ...}; throws facemo::Error naming
// the file for unreadable input or an unknown kind.
nlohmann::json DescribePath(const std::filesystem::path& path);

// Human-readable summary of DescribePath's result; `verbose` lists label files' and TextGrid
// tiers' intervals too (facemo-info -v).
std::string FormatInfo(const nlohmann::json& info, bool verbose = false);

}  // namespace facemo
