// File checksums for take manifests: SHA-256 from FFmpeg's libavutil (av_hash).
#pragma once

#include <filesystem>
#include <string>

namespace facemo {

// Lower-case hex SHA-256 of a file's bytes; throws facemo::Error naming the file.
std::string Sha256OfFile(const std::filesystem::path& path);

}  // namespace facemo
