#include "learn/lip_take.h"

#include "core/error.h"

namespace facemo::learn {

std::vector<std::string> DefaultLipMarkers() {
  return {"UL", "LL", "ULL", "ULR", "LLL", "LLR", "LCL", "LCR", "CHIN", "JAW"};
}

LipTake ReadLipTake(const std::filesystem::path& folder, const std::vector<std::string>& markers) {
  const Take take = WithContext("take " + folder.string(), [&] {
    return ReadTakeFolder(folder, {.verify_checksums = true, .read_audio = false});
  });
  return LipTakeFromTake(take, folder, markers);
}

LipTake LipTakeFromTake(const Take& take, const std::filesystem::path& folder,
                        const std::vector<std::string>& markers) {
  return WithContext("take " + folder.string(), [&] {
    LipTake t;
    t.name = folder.filename().string();
    t.sentence = take.manifest.sentence;
    t.expression = take.manifest.expression;
    t.rate_hz = take.markers.rate_hz;
    if (!(t.rate_hz > 0)) ThrowFieldError((folder / "take.c3d").string(), "rate", "> 0", "0");
    auto it = take.attachments.find("phones");
    if (it == take.attachments.end()) {
      ThrowFieldError((folder / "take.json").string(), "files.phones",
                      "phone labels (run facemo-align on the take)", "none");
    }
    t.phones = ReadLabelFile(folder / it->second);
    std::vector<int> idx;
    for (const auto& m : markers) {
      const int i = take.markers.FindMarker(m);
      if (i < 0) {
        ThrowFieldError((folder / "take.c3d").string(), "POINT:LABELS", "the lip marker " + m,
                        "no such label");
      }
      idx.push_back(i);
    }
    const int64_t n = take.markers.frame_count;
    t.frames.resize(static_cast<Eigen::Index>(3 * idx.size()), n);
    t.valid.assign(static_cast<size_t>(n), true);
    for (int64_t f = 0; f < n; ++f) {
      for (size_t k = 0; k < idx.size(); ++k) {
        const size_t s = take.markers.sample_index(f, idx[k]);
        if (!SampleHasPosition(take.markers.flags[s])) t.valid[static_cast<size_t>(f)] = false;
        const Eigen::Vector3f p = take.markers.position(f, idx[k]);
        t.frames.block<3, 1>(static_cast<Eigen::Index>(3 * k), f) = p.cast<double>();
      }
      if (!t.frames.col(f).allFinite()) t.valid[static_cast<size_t>(f)] = false;
    }
    return t;
  });
}

}  // namespace facemo::learn
