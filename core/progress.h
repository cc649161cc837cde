// Progress reporting for long work (docs/progress.md). Stage functions take a Progress& and call
// Begin/Advance/End; the CLI layer decides how it shows: a bar on a terminal, JSON lines on stderr
// for tools that drive us, or nothing.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace facemo {

enum class ProgressMode { kAuto, kBar, kJson, kNone };

class Progress {
 public:
  // kAuto becomes kBar when stderr is a terminal, kNone otherwise.
  explicit Progress(ProgressMode mode = ProgressMode::kNone, std::FILE* out = stderr);

  // Starts a stage of `total` units (0 = unknown); a new Begin ends the previous stage.
  void Begin(const std::string& stage, int64_t total);
  void Advance(int64_t units = 1);
  void Set(int64_t done);
  void End();

  ProgressMode mode() const { return mode_; }
  // A progress that shows nothing, for tests and library callers that do not care.
  static Progress& Silent();

 private:
  void Emit(bool force);

  ProgressMode mode_;
  std::FILE* out_;
  std::string stage_;
  int64_t total_ = 0;
  int64_t done_ = 0;
  bool active_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_emit_;
};

}  // namespace facemo
