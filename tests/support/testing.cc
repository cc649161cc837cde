#include "tests/support/testing.h"

#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace facemo::testing {

namespace {
std::atomic<int> g_scratch_count{0};
constexpr const char* kDefaultSharedData = FACEMO_DEFAULT_SHARED_DATA;
constexpr const char* kDefaultBinDir = FACEMO_DEFAULT_BIN_DIR;
}  // namespace

ScratchDir::ScratchDir() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "facemo";
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  path_ = std::filesystem::temp_directory_path() /
          ("facemo-test-" + name + "-" + std::to_string(::getpid()) + "-" +
           std::to_string(g_scratch_count++));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  if (std::getenv("FACEMO_KEEP_SCRATCH") == nullptr) std::filesystem::remove_all(path_, ec);
}

std::filesystem::path SharedDataDir() {
  const char* env = std::getenv("FACEMO_SHARED_DATA");
  std::filesystem::path dir = env ? env : kDefaultSharedData;
  return std::filesystem::is_directory(dir) ? dir : std::filesystem::path();
}

std::filesystem::path SharedData(const std::string& relative) {
  const std::filesystem::path dir = SharedDataDir();
  if (dir.empty()) return {};
  const std::filesystem::path p = dir / relative;
  return std::filesystem::exists(p) ? p : std::filesystem::path();
}

namespace {
std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

std::vector<std::vector<double>> ReadCsvNumbers(const std::filesystem::path& path,
                                                std::vector<std::string>* header) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  if (header) {
    std::stringstream hs(line);
    for (std::string h; std::getline(hs, h, ',');) header->push_back(h);
  }
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::stringstream ls(line);
    for (std::string v; std::getline(ls, v, ',');) r.push_back(std::stod(v));
    rows.push_back(r);
  }
  return rows;
}

std::string ReadFileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<std::string> FilesMentioning(const std::filesystem::path& folder,
                                         const std::string& needle) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(folder)) {
    if (e.is_regular_file() && e.file_size() < (64u << 20) &&
        ReadFileBytes(e.path()).find(needle) != std::string::npos)
      out.push_back(std::filesystem::relative(e.path(), folder).string());
  }
  return out;
}

std::vector<std::string> EmptyFolders(const std::filesystem::path& folder) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(folder))
    if (e.is_directory() && std::filesystem::is_empty(e.path()))
      out.push_back(std::filesystem::relative(e.path(), folder).string());
  return out;
}

std::filesystem::path BinDir() {
  const char* bin = std::getenv("FACEMO_BIN_DIR");
  return bin ? bin : kDefaultBinDir;
}

CommandResult RunFacemo(const std::string& verb, const std::vector<std::string>& args) {
  std::string cmd = Quote((BinDir() / ("facemo-" + verb)).string());
  for (const auto& a : args) cmd += " " + Quote(a);
  ScratchDir io;
  const auto out = io / "stdout", err = io / "stderr";
  cmd += " >" + Quote(out.string()) + " 2>" + Quote(err.string()) + " </dev/null";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadFileBytes(out);
  r.err = ReadFileBytes(err);
  return r;
}

}  // namespace facemo::testing
