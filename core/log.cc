#include "core/log.h"

#include <cstdio>

#include "core/version.h"

namespace facemo {
namespace {
LogLevel g_level = LogLevel::kNormal;
}

void SetLogLevel(LogLevel level) { g_level = level; }
LogLevel GetLogLevel() { return g_level; }

void LogInfo(const std::string& message) {
  if (g_level != LogLevel::kQuiet) std::fprintf(stderr, "%s\n", message.c_str());
}
void LogVerbose(const std::string& message) {
  if (g_level == LogLevel::kVerbose) std::fprintf(stderr, "%s\n", message.c_str());
}
void LogWarning(const std::string& message) {
  std::fprintf(stderr, "warning: %s\n", message.c_str());
}

std::string VersionString() {
  return std::string("facemo ") + kFacemoVersion + " (git " + kFacemoGitRevision + ")";
}

}  // namespace facemo
