#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include "core/error.h"

namespace facemo {
namespace {

std::atomic<unsigned> g_temp_counter{0};

std::string Errno() { return std::strerror(errno); }

void SyncPath(const std::filesystem::path& path, bool directory) {
  int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) return;  // best effort for folders on file systems that refuse it
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::filesystem::path TemporaryNameFor(const std::filesystem::path& path) {
  std::filesystem::path temp = path;
  temp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(g_temp_counter++);
  return temp;
}

void SyncFileAndFolder(const std::filesystem::path& path) {
  SyncPath(path, false);
  std::filesystem::path folder = path.parent_path();
  SyncPath(folder.empty() ? std::filesystem::path(".") : folder, true);
}

AtomicFile::AtomicFile(std::filesystem::path path)
    : path_(std::move(path)), temp_path_(TemporaryNameFor(path_)) {
  file_ = std::fopen(temp_path_.c_str(), "wb");
  if (file_ == nullptr) {
    throw Error(path_.string() + ": cannot create temporary file '" + temp_path_.string() +
                "': " + Errno());
  }
}

AtomicFile::~AtomicFile() {
  if (file_ != nullptr) std::fclose(file_);
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
  }
}

void AtomicFile::Write(const void* data, size_t bytes) {
  if (bytes == 0) return;
  if (std::fwrite(data, 1, bytes, file_) != bytes) {
    throw Error(path_.string() + ": write failed: " + Errno());
  }
}

void AtomicFile::Commit() {
  if (std::fflush(file_) != 0 || ::fsync(::fileno(file_)) != 0) {
    throw Error(path_.string() + ": flush failed: " + Errno());
  }
  std::fclose(file_);
  file_ = nullptr;
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    throw Error(path_.string() + ": cannot rename temporary file into place: " + Errno());
  }
  committed_ = true;
  SyncFileAndFolder(path_);
}

void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path& temp)>& writer) {
  const std::filesystem::path temp = TemporaryNameFor(path);
  try {
    writer(temp);
    SyncPath(temp, false);
    if (std::rename(temp.c_str(), path.c_str()) != 0) {
      throw Error(path.string() + ": cannot rename temporary file into place: " + Errno());
    }
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw;
  }
  SyncFileAndFolder(path);
}

void WriteTextFileAtomically(const std::filesystem::path& path, std::string_view text) {
  AtomicFile file(path);
  file.Write(text);
  file.Commit();
}

}  // namespace facemo
