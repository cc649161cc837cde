// Diagnostics on stderr, shared by every library and executable: what --quiet / --verbose of the
// CLI layer (core/cli.h) set. Libraries include this header, not cli.h, so that only the
// executables compile CLI11.
#pragma once

#include <string>

namespace facemo {

enum class LogLevel { kQuiet, kNormal, kVerbose };

// Diagnostics go to stderr; data goes to stdout or -o.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
void LogInfo(const std::string& message);     // hidden by --quiet
void LogVerbose(const std::string& message);  // shown by --verbose
void LogWarning(const std::string& message);  // always shown

// "facemo 0.1.0 (git abc1234)"
std::string VersionString();

}  // namespace facemo
