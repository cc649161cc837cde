// Base64 (RFC 4648, with padding) of bytes, as data URIs and pages that embed files need; FFmpeg's
// libavutil encodes.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace facemo {

// Throws facemo::Error for inputs of 1.5 GiB or more (libavutil counts in int).
std::string Base64Encode(std::span<const uint8_t> bytes);

}  // namespace facemo
