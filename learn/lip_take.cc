#include "learn/lip_take.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/numbers.h"
#include "core/phonesets.h"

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

double PhoneMiddle(const TimedLabel& p) { return 0.5 * (p.start_s + p.end_s); }

int64_t NearestFrame(const LipTake& t, double time) {
  return std::clamp<int64_t>(std::llround(time * t.rate_hz), 0, t.frames.cols() - 1);
}

std::vector<double> FrameTimes(const LipTake& t) {
  std::vector<double> times(static_cast<size_t>(t.frames.cols()));
  for (size_t f = 0; f < times.size(); ++f) times[f] = static_cast<double>(f) / t.rate_hz;
  return times;
}

KeyShapes PhoneMiddleKeyShapes(const std::vector<LipTake>& takes) {
  std::map<std::string, std::pair<Eigen::VectorXd, int>> sum;
  for (const auto& t : takes) {
    for (const auto& p : t.phones) {
      const int64_t f = NearestFrame(t, PhoneMiddle(p));
      if (!t.valid[static_cast<size_t>(f)]) continue;
      auto& s = sum[p.label];
      if (s.second == 0) s.first = Eigen::VectorXd::Zero(t.frames.rows());
      s.first += t.frames.col(f);
      ++s.second;
    }
  }
  KeyShapes keys;
  for (const auto& [label, s] : sum) keys[label] = s.first / s.second;
  return keys;
}

LipTake Slice(const LipTake& take, double t0, double t1) {
  LipTake out = take;
  out.phones.clear();
  for (const auto& p : take.phones) {
    const double m = PhoneMiddle(p);
    if (m >= t0 && m < t1) out.phones.push_back(p);
  }
  // Frames outside the span are not valid for this slice (times are kept).
  for (Eigen::Index f = 0; f < take.frames.cols(); ++f) {
    const double t = f / take.rate_hz;
    if (t < t0 || t >= t1) out.valid[static_cast<size_t>(f)] = false;
  }
  out.name = take.name + "[" + std::to_string(t0) + "," + std::to_string(t1) + ")";
  return out;
}

LipTake Mask(const LipTake& take, double t0, double t1) {
  LipTake out = take;
  for (Eigen::Index f = 0; f < take.frames.cols(); ++f) {
    const double t = f / take.rate_hz;
    if (t < t0 || t >= t1) out.valid[static_cast<size_t>(f)] = false;
  }
  out.name = take.name + "[" + FormatFixed(t0, 3) + "," + FormatFixed(std::min(t1, 1e6), 3) + ")";
  return out;
}

std::vector<TimedLabel> ContextPhones(const std::vector<TimedLabel>& phones,
                                      const KeyShapes& keys) {
  std::vector<TimedLabel> out;
  for (const auto& p : phones) {
    if (!IsPauseLabel(p.label) || keys.count(p.label)) out.push_back(p);
  }
  return out;
}

void InterpolateMissingColumns(const std::vector<bool>& known, Eigen::MatrixXd* y) {
  const Eigen::Index n = y->cols();
  Eigen::Index last = -1;  // the last known frame before f
  for (Eigen::Index f = 0; f < n; ++f) {
    if (known[static_cast<size_t>(f)]) {
      last = f;
      continue;
    }
    Eigen::Index next = f;
    while (next < n && !known[static_cast<size_t>(next)]) ++next;
    if (last < 0 && next >= n) return;  // nothing known
    for (Eigen::Index g = f; g < next; ++g) {
      if (last < 0) {
        y->col(g) = y->col(next);
      } else if (next >= n) {
        y->col(g) = y->col(last);
      } else {
        const double u = static_cast<double>(g - last) / static_cast<double>(next - last);
        y->col(g) = (1 - u) * y->col(last) + u * y->col(next);
      }
    }
    f = next - 1;
  }
}

void InterpolateUncovered(const std::vector<TimedLabel>& phones, const std::vector<double>& times,
                          Eigen::MatrixXd* y) {
  const Eigen::Index n = y->cols();
  if (phones.empty() || n == 0) return;
  std::vector<bool> covered(static_cast<size_t>(n), false);
  size_t i = 0;
  for (Eigen::Index f = 0; f < n; ++f) {
    const double t = times[static_cast<size_t>(f)];
    while (i < phones.size() && phones[i].end_s <= t) ++i;
    covered[static_cast<size_t>(f)] = i < phones.size() && phones[i].start_s <= t;
  }
  InterpolateMissingColumns(covered, y);
}

}  // namespace facemo::learn
