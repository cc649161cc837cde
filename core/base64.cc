#include "core/base64.h"

#include <climits>

extern "C" {
#include <libavutil/base64.h>
}

#include "core/error.h"

namespace facemo {

std::string Base64Encode(std::span<const uint8_t> bytes) {
  constexpr size_t kLargest = (static_cast<size_t>(INT_MAX) / 4) * 3 - 3;
  if (bytes.size() > kLargest)
    throw Error("base64: " + std::to_string(bytes.size()) + " bytes is more than 1.5 GiB");
  const size_t encoded = (bytes.size() + 2) / 3 * 4;
  std::string out(encoded + 1, '\0');  // with the NUL libavutil writes
  if (av_base64_encode(out.data(), static_cast<int>(out.size()), bytes.data(),
                       static_cast<int>(bytes.size())) == nullptr)
    throw Error("base64: the encoder refused " + std::to_string(bytes.size()) + " bytes");
  out.resize(encoded);
  return out;
}

}  // namespace facemo
