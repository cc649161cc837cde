// Outputs are written to a temporary name beside the target and renamed into place, so a crash
// never leaves half a file under the real name (docs/CONVENTIONS.md, rule 4).
#pragma once

#include <cstdio>
#include <filesystem>
#include <functional>
#include <string_view>

namespace facemo {

// A file opened under "<path>.tmp-<pid>-<n>"; Commit() flushes, fsyncs and renames it onto path.
// If destroyed without Commit() (an exception on the way), the temporary is removed.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void Write(const void* data, size_t bytes);
  void Write(std::string_view text) { Write(text.data(), text.size()); }
  void Commit();

  const std::filesystem::path& temp_path() const { return temp_path_; }

 private:
  std::filesystem::path path_;
  std::filesystem::path temp_path_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

// For libraries that want a file name (libsndfile, tinygltf, FFmpeg): writer(temp) writes the
// temporary file, then it is fsynced and renamed onto path; on failure the temporary is removed.
void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path& temp)>& writer);

void WriteTextFileAtomically(const std::filesystem::path& path, std::string_view text);

// A unique temporary name beside path.
std::filesystem::path TemporaryNameFor(const std::filesystem::path& path);

// fsync an existing file (and its folder, so the rename is durable too).
void SyncFileAndFolder(const std::filesystem::path& path);

}  // namespace facemo
