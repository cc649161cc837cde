#include "core/checksum.h"

extern "C" {
#include <libavutil/hash.h>
}

#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "core/error.h"

namespace facemo {

std::string Sha256OfFile(const std::filesystem::path& path) {
  AVHashContext* raw = nullptr;
  if (av_hash_alloc(&raw, "SHA256") < 0) throw Error("libavutil: SHA256 is not available");
  std::unique_ptr<AVHashContext, void (*)(AVHashContext*)> ctx(
      raw, [](AVHashContext* c) { av_hash_freep(&c); });
  av_hash_init(ctx.get());
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw Error(path.string() + ": cannot open for checksum: " + std::strerror(errno));
  std::vector<uint8_t> buf(1 << 20);
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f.get())) > 0) {
    av_hash_update(ctx.get(), buf.data(), n);
  }
  if (std::ferror(f.get())) throw Error(path.string() + ": read failed during checksum");
  char hex[2 * AV_HASH_MAX_SIZE + 1];
  av_hash_final_hex(ctx.get(), reinterpret_cast<uint8_t*>(hex), sizeof hex);
  return hex;
}

}  // namespace facemo
