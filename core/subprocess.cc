#include "core/subprocess.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "core/error.h"

extern char** environ;

namespace facemo {
namespace {

struct Pipe {
  int fd[2] = {-1, -1};
  Pipe() {
    if (::pipe2(fd, O_CLOEXEC) != 0) throw Error(std::string("pipe: ") + std::strerror(errno));
  }
  ~Pipe() {
    for (int f : fd) {
      if (f >= 0) ::close(f);
    }
  }
  int take(int i) {
    const int f = fd[i];
    fd[i] = -1;
    return f;
  }
};

int Spawn(const std::vector<std::string>& argv, Pipe* in, Pipe* out, Pipe& err) {
  if (argv.empty()) throw Error("RunProcess: no program given");
  ::signal(SIGPIPE, SIG_IGN);  // a child that closes its stdin shows as EPIPE, not as our death
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (in)
    posix_spawn_file_actions_adddup2(&actions, in->fd[0], STDIN_FILENO);
  else
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  if (out)
    posix_spawn_file_actions_adddup2(&actions, out->fd[1], STDOUT_FILENO);
  else
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, err.fd[1], STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw Error("cannot start '" + argv[0] + "': " + std::strerror(rc));
  return pid;
}

int Wait(int pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string Tail(const std::string& s, size_t n) {
  return s.size() <= n ? s : "..." + s.substr(s.size() - n);
}

// A child's stderr as part of our message: without the trailing newline and without a facemo
// child's "Run with --help" trailer, which points at the child's flags, not the user's.
std::string ChildMessage(std::string err) {
  const std::string trailer = "Run with --help for more information.";
  const size_t t = err.rfind(trailer);
  if (t != std::string::npos) err.erase(t, trailer.size());
  while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
  return Tail(err, 600);
}

}  // namespace

ProcessResult RunProcess(const std::vector<std::string>& argv, std::string_view stdin_data) {
  Pipe in, out, err;
  const int pid = Spawn(argv, &in, &out, err);
  ::close(in.take(0));
  ::close(out.take(1));
  ::close(err.take(1));
  int in_fd = in.take(1), out_fd = out.take(0), err_fd = err.take(0);
  ProcessResult r;
  size_t written = 0;
  if (stdin_data.empty()) {
    ::close(in_fd);
    in_fd = -1;
  } else {
    ::fcntl(in_fd, F_SETFL, O_NONBLOCK);
  }
  // Poll all three pipes so a chatty child never deadlocks against a full pipe.
  char buf[65536];
  while (out_fd >= 0 || err_fd >= 0) {
    pollfd fds[3];
    int n = 0;
    if (out_fd >= 0) fds[n++] = {out_fd, POLLIN, 0};
    if (err_fd >= 0) fds[n++] = {err_fd, POLLIN, 0};
    if (in_fd >= 0) fds[n++] = {in_fd, POLLOUT, 0};
    if (::poll(fds, static_cast<nfds_t>(n), -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < n; ++i) {
      if (fds[i].revents == 0) continue;
      if (fds[i].fd == in_fd) {
        const ssize_t w = ::write(in_fd, stdin_data.data() + written, stdin_data.size() - written);
        if (w > 0) written += static_cast<size_t>(w);
        if (w < 0 && errno != EAGAIN) written = stdin_data.size();  // child closed its stdin
        if (written >= stdin_data.size()) {
          ::close(in_fd);
          in_fd = -1;
        }
        continue;
      }
      const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
      if (got > 0) {
        (fds[i].fd == out_fd ? r.out : r.err).append(buf, static_cast<size_t>(got));
      } else {
        ::close(fds[i].fd);
        (fds[i].fd == out_fd ? out_fd : err_fd) = -1;
      }
    }
  }
  if (in_fd >= 0) ::close(in_fd);
  r.exit_code = Wait(pid);
  return r;
}

std::string RunProcessChecked(const std::vector<std::string>& argv, std::string_view stdin_data) {
  ProcessResult r = RunProcess(argv, stdin_data);
  if (r.exit_code != 0) {
    throw Error(std::filesystem::path(argv[0]).filename().string() + " exited with code " +
                std::to_string(r.exit_code) + ": " + ChildMessage(r.err));
  }
  return std::move(r.out);
}

StreamingProcess::StreamingProcess(const std::vector<std::string>& argv) : program_(argv.at(0)) {
  Pipe in, err;
  pid_ = Spawn(argv, &in, nullptr, err);
  ::close(in.take(0));
  ::close(err.take(1));
  stdin_fd_ = in.take(1);
  stderr_fd_ = err.take(0);
  ::fcntl(stderr_fd_, F_SETFL, O_NONBLOCK);
  ::fcntl(stdin_fd_, F_SETFL, O_NONBLOCK);
  ::signal(SIGPIPE, SIG_IGN);  // a child that dies shows as EPIPE on write, not as our death
}

StreamingProcess::~StreamingProcess() {
  if (!finished_ && pid_ > 0) {
    if (stdin_fd_ >= 0) ::close(stdin_fd_);
    ::kill(pid_, SIGTERM);
    Wait(pid_);
  }
  if (stderr_fd_ >= 0) ::close(stderr_fd_);
}

void StreamingProcess::Write(const void* data, size_t bytes) {
  const char* p = static_cast<const char*>(data);
  char buf[4096];
  while (bytes > 0) {
    // Wait until the child can take input, draining its stderr meanwhile so that it never blocks
    // on a full stderr pipe while we block on its full stdin.
    pollfd fds[2] = {{stdin_fd_, POLLOUT, 0}, {stderr_fd_, POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      throw Error("'" + program_ + "': poll failed: " + std::strerror(errno));
    }
    if (fds[1].revents != 0) {
      for (ssize_t n; (n = ::read(stderr_fd_, buf, sizeof buf)) > 0;)
        err_.append(buf, static_cast<size_t>(n));
    }
    if (fds[0].revents == 0) continue;
    const ssize_t w = ::write(stdin_fd_, p, bytes);
    if (w < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      throw Error("'" + program_ + "' stopped reading its input: " + std::strerror(errno) + ": " +
                  Tail(err_, 600));
    }
    p += w;
    bytes -= static_cast<size_t>(w);
  }
}

void StreamingProcess::Finish() {
  ::close(stdin_fd_);
  stdin_fd_ = -1;
  ::fcntl(stderr_fd_, F_SETFL, 0);
  char buf[4096];
  for (ssize_t n; (n = ::read(stderr_fd_, buf, sizeof buf)) > 0;)
    err_.append(buf, static_cast<size_t>(n));
  const int code = Wait(pid_);
  finished_ = true;
  if (code != 0)
    throw Error("'" + program_ + "' exited with code " + std::to_string(code) + ": " +
                Tail(err_, 600));
}

bool ProgramAvailable(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= p.size()) {
    const size_t colon = p.find(':', start);
    const std::string dir =
        p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    if (!dir.empty() && ::access((std::filesystem::path(dir) / program).c_str(), X_OK) == 0)
      return true;
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return false;
}

std::string SiblingExecutable(const std::string& name) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path sibling = self.parent_path() / name;
    if (std::filesystem::exists(sibling, ec)) return sibling.string();
  }
  return name;
}

}  // namespace facemo
