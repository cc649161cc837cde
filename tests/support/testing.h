// Helpers every test uses: a scratch folder per test, the real recordings in ../shared/data (with
// a clear skip when absent), and running facemo executables as a user would.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

namespace facemo::testing {

// A fresh, empty folder for the running test, removed when the object goes out of scope.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// ../shared/data (FACEMO_SHARED_DATA), or empty when it is absent.
std::filesystem::path SharedDataDir();

// Path of one file in shared data, or empty when absent (the caller skips).
std::filesystem::path SharedData(const std::string& relative);

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// The whole file as bytes ("" if it cannot be opened).
std::string ReadFileBytes(const std::filesystem::path& path);
// The rows of a CSV of numbers after its header line (the header's names in *header if given).
std::vector<std::vector<double>> ReadCsvNumbers(const std::filesystem::path& path,
                                                std::vector<std::string>* header = nullptr);

// The message of the facemo::Error `f` throws (of the type E, Error by default), or "no error".
template <class E = facemo::Error, class F>
std::string ErrorMessage(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "no error";
}

// What an output folder must not hold: files that mention `needle` (e.g. ".partial": a path into
// the temporary folder the output was built in, stale once it is renamed), and empty folders
// (e.g. a plots/ no plot was drawn into). Paths relative to `folder`.
std::vector<std::string> FilesMentioning(const std::filesystem::path& folder,
                                         const std::string& needle);
std::vector<std::string> EmptyFolders(const std::filesystem::path& folder);

// The folder of the facemo executables: $FACEMO_BIN_DIR, else the build's bin/.
std::filesystem::path BinDir();

// Runs build/bin/facemo-<verb> with the arguments (each shell-quoted), capturing both streams.
CommandResult RunFacemo(const std::string& verb, const std::vector<std::string>& args);

}  // namespace facemo::testing

// Skips the test when a shared-data file is missing, saying which and why.
#define FACEMO_REQUIRE_SHARED(var, relative)                                                       \
  const std::filesystem::path var = ::facemo::testing::SharedData(relative);                       \
  if (var.empty()) {                                                                               \
    GTEST_SKIP() << "../shared/data/" << (relative)                                                \
                 << " is absent: this test reads real recordings in place and skips without them"; \
  }
