// For the capture tests: facemo-rig run in the background on a free loopback port, serving the
// bundled take (or another session) with the faults its options ask for.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace facemo::drivers {

inline const std::filesystem::path kTake =
    std::filesystem::path(FACEMO_SOURCE_DIR) / "fixtures/session/s026_happy";
inline const std::string kBin = FACEMO_BIN_DIR;

// facemo-rig in the background, its URI read from its first line of output.
struct Rig {
  pid_t pid = -1;
  std::string uri;
  // once: serve one client, then exit (--once); false: serve until stopped.
  explicit Rig(const std::vector<std::string>& args, const std::filesystem::path& dir,
               bool once = true) {
    // Removed before the child starts: a second rig in the same folder must not have its URI
    // read from the first one's output before its child rewrites it (a loaded machine showed that
    // race: "connection refused" on the first rig's closed port).
    const std::filesystem::path out = dir / "rig.out";
    std::filesystem::remove(out);
    pid = fork();
    if (pid == 0) {
      std::vector<std::string> argv = {
          kBin + "/facemo-rig", "--session", kTake.string(), "--port", "0", "-q"};
      if (once) argv.push_back("--once");
      argv.insert(argv.end(), args.begin(), args.end());
      std::vector<char*> c;
      for (auto& a : argv) c.push_back(a.data());
      c.push_back(nullptr);
      if (!freopen(out.c_str(), "w", stdout)) _exit(127);
      execv(c[0], c.data());
      _exit(127);
    }
    for (int i = 0; i < 200 && uri.empty(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::ifstream in(out);
      std::getline(in, uri);
    }
  }
  ~Rig() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
  }
};

}  // namespace facemo::drivers
