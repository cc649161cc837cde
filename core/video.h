// Writing MP4 videos for people to watch (the performer's reference video, synthesis previews):
// raw BGR frames streamed into FFmpeg (H.264, yuv420p) with a mono sound track muxed in sync
// (AAC), written to a temporary name and renamed. Single-threaded x264 with the bitexact flags:
// the same frames and audio give the same bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "core/wav.h"

namespace facemo {

struct VideoSpec {
  int width = 640;
  int height = 480;
  int rate_num = 30000;  // frames per second as a fraction (29.97 = 30000/1001)
  int rate_den = 1001;
  int crf = 28;  // x264 quality: lower is better
  // SMPTE timecode of the first frame, "HH:MM:SS:FF" (";" before the frames for drop-frame),
  // written as the container's timecode track (MP4/MOV tmcd) as a camera jammed to a clock
  // does; empty: none.
  std::string timecode;
};

// Frame k (0 <= k < frame_count) is drawn by draw(k, bgr) into width x height x 3 bytes. audio
// may be empty (a silent video). Throws facemo::Error with FFmpeg's message on failure.
void WriteMp4(const std::filesystem::path& path, const VideoSpec& spec, int64_t frame_count,
              const std::function<void(int64_t frame, unsigned char* bgr)>& draw,
              const Audio& audio);

}  // namespace facemo
