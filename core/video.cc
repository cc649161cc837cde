#include "core/video.h"

#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/subprocess.h"

namespace facemo {

void WriteMp4(const std::filesystem::path& path, const VideoSpec& spec, int64_t frame_count,
              const std::function<void(int64_t frame, unsigned char* bgr)>& draw,
              const Audio& audio) {
  if (spec.width <= 0 || spec.height <= 0 || spec.width % 2 || spec.height % 2 ||
      spec.rate_num <= 0 || spec.rate_den <= 0)
    throw Error(path.string() + ": video size must be even and positive, the rate positive");
  const bool with_audio = audio.frame_count() > 0;
  const std::filesystem::path wav = TemporaryNameFor(path.string() + ".wav");
  if (with_audio) WriteWav(wav, audio);
  struct Cleanup {
    std::filesystem::path p;
    ~Cleanup() {
      std::error_code ec;
      std::filesystem::remove(p, ec);
    }
  } cleanup{wav};
  WriteAtomically(path, [&](const std::filesystem::path& temp) {
    std::vector<std::string> argv = {
        "ffmpeg",     "-hide_banner",
        "-loglevel",  "error",
        "-nostdin",   "-y",
        "-f",         "rawvideo",
        "-pix_fmt",   "bgr24",
        "-s",         std::to_string(spec.width) + "x" + std::to_string(spec.height),
        "-framerate", std::to_string(spec.rate_num) + "/" + std::to_string(spec.rate_den),
        "-i",         "-"};
    if (with_audio) argv.insert(argv.end(), {"-i", wav.string(), "-map", "0:v", "-map", "1:a"});
    argv.insert(argv.end(), {"-c:v", "libx264", "-preset", "veryfast", "-crf",
                             std::to_string(spec.crf), "-pix_fmt", "yuv420p", "-threads", "1"});
    if (!spec.timecode.empty()) argv.insert(argv.end(), {"-timecode", spec.timecode});
    if (with_audio)
      argv.insert(argv.end(), {"-c:a", "aac", "-b:a", "96k", "-flags:a", "+bitexact"});
    argv.insert(argv.end(), {"-fflags", "+bitexact", "-flags:v", "+bitexact", "-map_metadata", "-1",
                             "-f", "mp4", temp.string()});
    StreamingProcess ffmpeg(argv);
    std::vector<unsigned char> frame(static_cast<size_t>(spec.width) * spec.height * 3);
    for (int64_t k = 0; k < frame_count; ++k) {
      draw(k, frame.data());
      ffmpeg.Write(frame.data(), frame.size());
    }
    ffmpeg.Finish();
  });
}

}  // namespace facemo
