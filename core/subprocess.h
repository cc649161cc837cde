// Running external programs that facemo drives (Festival, ffmpeg, node): no shell, arguments as
// given, stdin fed from memory, stdout and stderr captured. Failures name the program.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace facemo {

struct ProcessResult {
  int exit_code = -1;  // 128 + signal number when killed by a signal
  std::string out;
  std::string err;
};

// Runs argv[0] (looked up on PATH) with argv[1..], writing stdin_data to its stdin.
ProcessResult RunProcess(const std::vector<std::string>& argv, std::string_view stdin_data = {});

// Like RunProcess, but throws facemo::Error naming the program, its exit code and the end of its
// stderr when it does not exit 0.
std::string RunProcessChecked(const std::vector<std::string>& argv,
                              std::string_view stdin_data = {});

// A child whose stdin is streamed to (e.g. raw video frames into ffmpeg).
class StreamingProcess {
 public:
  explicit StreamingProcess(const std::vector<std::string>& argv);
  ~StreamingProcess();
  StreamingProcess(const StreamingProcess&) = delete;
  StreamingProcess& operator=(const StreamingProcess&) = delete;

  void Write(const void* data, size_t bytes);  // throws if the child has gone
  // Closes stdin, waits; throws facemo::Error with stderr's tail if the exit code is not 0.
  void Finish();

 private:
  std::string program_;
  int pid_ = -1;
  int stdin_fd_ = -1;
  int stderr_fd_ = -1;
  std::string err_;
  bool finished_ = false;
};

// True if `program` is found on PATH.
bool ProgramAvailable(const std::string& program);

// Another facemo executable: `name` in the folder of the running program when it is there
// (build/bin, an install's bin), else `name` alone (looked up on PATH).
std::string SiblingExecutable(const std::string& name);

}  // namespace facemo
