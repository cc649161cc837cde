#include "core/progress.h"

#include <unistd.h>

#include <nlohmann/json.hpp>

namespace facemo {

Progress::Progress(ProgressMode mode, std::FILE* out) : mode_(mode), out_(out) {
  if (mode_ == ProgressMode::kAuto) {
    mode_ = ::isatty(::fileno(out_)) ? ProgressMode::kBar : ProgressMode::kNone;
  }
}

Progress& Progress::Silent() {
  static Progress silent(ProgressMode::kNone);
  return silent;
}

void Progress::Begin(const std::string& stage, int64_t total) {
  if (active_) End();
  stage_ = stage;
  total_ = total;
  done_ = 0;
  active_ = true;
  start_ = std::chrono::steady_clock::now();
  last_emit_ = start_;
  if (mode_ == ProgressMode::kJson) {
    nlohmann::json j = {{"event", "begin"}, {"stage", stage_}, {"total", total_}};
    std::fprintf(out_, "%s\n", j.dump().c_str());
    std::fflush(out_);
  } else {
    Emit(true);
  }
}

void Progress::Advance(int64_t units) { Set(done_ + units); }

void Progress::Set(int64_t done) {
  done_ = done;
  Emit(false);
}

void Progress::End() {
  if (!active_) return;
  if (total_ > 0) done_ = total_;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (mode_ == ProgressMode::kJson) {
    nlohmann::json j = {
        {"event", "end"}, {"stage", stage_}, {"done", done_}, {"elapsed_s", elapsed}};
    std::fprintf(out_, "%s\n", j.dump().c_str());
    std::fflush(out_);
  } else if (mode_ == ProgressMode::kBar) {
    Emit(true);
    std::fprintf(out_, " %.1fs\n", elapsed);
    std::fflush(out_);
  }
  active_ = false;
}

void Progress::Emit(bool force) {
  if (mode_ == ProgressMode::kNone) return;
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - last_emit_ < std::chrono::milliseconds(100)) return;
  last_emit_ = now;
  const double fraction =
      total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 0.0;
  if (mode_ == ProgressMode::kJson) {
    nlohmann::json j = {
        {"event", "progress"}, {"stage", stage_}, {"done", done_}, {"total", total_}};
    if (total_ > 0) j["fraction"] = fraction;
    std::fprintf(out_, "%s\n", j.dump().c_str());
  } else {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth + 0.5);
    std::string bar(static_cast<size_t>(filled), '#');
    bar.resize(kWidth, '.');
    if (total_ > 0) {
      std::fprintf(out_, "\r%-24s [%s] %3d%%", stage_.c_str(), bar.c_str(),
                   static_cast<int>(fraction * 100.0 + 0.5));
    } else {
      std::fprintf(out_, "\r%-24s %lld", stage_.c_str(), static_cast<long long>(done_));
    }
  }
  std::fflush(out_);
}

}  // namespace facemo
