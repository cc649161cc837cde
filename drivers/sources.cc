#include "drivers/sources.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "drivers/qtm.h"

namespace facemo::drivers {
namespace {

// Messages from a file or a take folder, paced by their capture times.
class ReplaySource : public MarkerSource {
 public:
  ReplaySource(std::filesystem::path path, Pace pace) : path_(std::move(path)), pace_(pace) {
    if (std::filesystem::is_directory(path_)) {
      const Take take = ReadTakeFolder(path_);
      for (const auto& m : TakeToMessages(take, "replay of " + path_.string()))
        queued_.push_back({m, queued_.size(), 0, 0});
      from_folder_ = true;
    } else {
      in_.open(path_, std::ios::binary);
      if (!in_) throw Error(path_.string() + ": cannot open");
    }
  }
  std::string name() const override { return "replay:" + path_.string(); }
  std::optional<DecodedMessage> Next(const std::atomic<bool>& stop) override {
    std::optional<DecodedMessage> d;
    if (from_folder_) {
      if (next_ < queued_.size()) d = queued_[next_++];
    } else {
      while (!(d = decoder_.Next()) && in_) {
        char buf[1 << 16];
        in_.read(buf, sizeof buf);
        decoder_.Feed(buf, static_cast<size_t>(in_.gcount()));
      }
      if (!d && decoder_.pending() > 0)
        LogWarning(path_.string() + ": " + std::to_string(decoder_.pending()) +
                   " bytes at the end are not a whole message (a truncated recording)");
    }
    if (!d) return std::nullopt;
    if (auto* f = std::get_if<Frame>(&d->message)) {
      if (pace_ == Pace::kRealtime) {
        if (!start_) start_ = std::make_pair(WallSeconds(), f->capture_time_s);
        const double due = start_->first + (f->capture_time_s - start_->second);
        while (!stop && WallSeconds() < due)
          std::this_thread::sleep_for(
              std::chrono::duration<double>(std::min(0.01, due - WallSeconds())));
      }
      f->receive_time_s = WallSeconds();
    }
    return d;
  }

 private:
  std::filesystem::path path_;
  Pace pace_;
  bool from_folder_ = false;
  std::vector<DecodedMessage> queued_;
  size_t next_ = 0;
  std::ifstream in_;
  Mks1Decoder decoder_{path_.string()};
  std::optional<std::pair<double, double>> start_;
};

class TcpSource : public MarkerSource {
 public:
  TcpSource(std::string host, int port, double reconnect_s)
      : host_(std::move(host)), port_(port), reconnect_s_(reconnect_s) {
    fd_ = TcpConnect(host_, port_);
    if (fd_ < 0)
      throw Error("mks1://" + host_ + ":" + std::to_string(port_) + ": connection refused");
  }
  ~TcpSource() override {
    if (fd_ >= 0) close(fd_);
  }
  std::string name() const override { return "mks1://" + host_ + ":" + std::to_string(port_); }
  std::optional<DecodedMessage> Next(const std::atomic<bool>& stop) override {
    for (;;) {
      if (auto d = decoder_->Next()) {
        if (auto* f = std::get_if<Frame>(&d->message)) f->receive_time_s = WallSeconds();
        if (std::holds_alternative<End>(d->message)) ended_ = true;
        return d;
      }
      if (stop) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, 100);
      if (r == 0) continue;
      char buf[1 << 16];
      const ssize_t n = r > 0 ? recv(fd_, buf, sizeof buf, 0) : -1;
      if (n > 0) {
        decoder_->Feed(buf, static_cast<size_t>(n));
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      // The peer closed: the end of the take, or a disconnect to survive.
      close(fd_);
      fd_ = -1;
      if (ended_) return std::nullopt;
      const double give_up = WallSeconds() + reconnect_s_;
      LogWarning(name() + ": disconnected mid-take; reconnecting for up to " +
                 std::to_string(static_cast<int>(reconnect_s_)) + " s");
      while (!stop && WallSeconds() < give_up && (fd_ = TcpConnect(host_, port_)) < 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (fd_ < 0) {
        notes.push_back("disconnected mid-take and not reconnected");
        return std::nullopt;
      }
      ++reconnects_;
      notes.push_back("reconnected after a disconnect at stream byte " +
                      std::to_string(decoder_->consumed()));
      LogInfo(name() + ": reconnected");
      decoder_ = std::make_unique<Mks1Decoder>(name());  // a new connection starts a new stream
    }
  }

 private:
  std::string host_;
  int port_;
  double reconnect_s_;
  int fd_ = -1;
  bool ended_ = false;
  std::unique_ptr<Mks1Decoder> decoder_ = std::make_unique<Mks1Decoder>(name());
};

}  // namespace

double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::unique_ptr<MarkerSource> OpenSource(const std::string& uri, Pace pace, double reconnect_s) {
  if (uri.rfind("replay:", 0) == 0) return std::make_unique<ReplaySource>(uri.substr(7), pace);
  for (const std::string scheme : {"mks1://", "qtm://"}) {
    if (uri.rfind(scheme, 0) != 0) continue;
    const std::string rest = uri.substr(scheme.size());
    const auto colon = rest.rfind(':');
    int port = scheme == "qtm://" ? 22223 : 0;
    double number = port;
    if (colon != std::string::npos && (!ParseNumber(rest.substr(colon + 1), number) ||
                                       number != std::floor(number) || number > 65535))
      number = 0;
    port = static_cast<int>(number);
    if (port <= 0 || port > 65535)
      throw UsageError("--source " + uri + ": expected " + scheme + "HOST:PORT");
    const std::string host = rest.substr(0, colon);
    if (scheme == "qtm://") return OpenQtmSource(host, port);
    return std::make_unique<TcpSource>(host, port, reconnect_s);
  }
  throw UsageError("--source " + uri +
                   ": expected mks1://HOST:PORT, qtm://HOST[:PORT] or replay:PATH");
}

std::vector<Message> TakeToMessages(const Take& take, const std::string& rig, double start_s) {
  const auto& m = take.markers;
  std::vector<Message> out;
  Hello hello;
  hello.frame_rate_hz = m.rate_hz;
  hello.timecode_standard = Mks1TimecodeCode(
      take.manifest.timecode ? std::optional(take.manifest.timecode->standard) : std::nullopt);
  hello.subframes_per_frame =
      take.manifest.timecode ? static_cast<uint8_t>(take.manifest.timecode->subframes_per_frame)
                             : 1;
  hello.rig = rig;
  out.push_back(hello);
  Describe d;
  d.subject = take.manifest.subject;
  d.take = take.manifest.take_id;
  d.sentence = take.manifest.sentence;
  d.expression = take.manifest.expression;
  d.labels = m.labels;
  out.push_back(d);
  out.push_back(StreamEvent{0, m.first_frame, "take start"});
  const int64_t tc0 = take.manifest.timecode ? take.manifest.timecode->ToFrameNumber() : -1;
  const int sub = take.manifest.timecode ? take.manifest.timecode->subframes_per_frame : 1;
  int64_t audio_at = 0;
  for (int64_t f = 0; f < m.frame_count; ++f) {
    Frame fr;
    fr.frame_number = m.first_frame + f;
    fr.capture_time_s = start_s + f / m.rate_hz;
    fr.send_time_s = fr.capture_time_s;
    if (tc0 >= 0) {
      fr.timecode_frame = static_cast<int32_t>(tc0 + f / sub);
      fr.subframe = static_cast<uint8_t>(f % sub);
    }
    fr.labelled.resize(static_cast<size_t>(m.marker_count()) * 4);
    for (int k = 0; k < m.marker_count(); ++k) {
      const size_t s = m.sample_index(f, k);
      float* p = &fr.labelled[static_cast<size_t>(k) * 4];
      if (SampleHasPosition(m.flags[s])) {
        const auto pos = m.position(f, k);
        p[0] = pos.x(), p[1] = pos.y(), p[2] = pos.z();
        p[3] = std::max(m.residuals_mm[s], 0.0f);
      } else {
        p[0] = p[1] = p[2] = 0.0f;
        p[3] = -1.0f;
      }
    }
    out.push_back(std::move(fr));
    // The audio of this frame's period.
    if (take.audio && take.audio->frame_count() > 0) {
      const auto& a = *take.audio;
      const auto until = std::min<int64_t>(
          a.frame_count(),
          static_cast<int64_t>(std::llround((f + 1) * a.sample_rate_hz / m.rate_hz)));
      if (until > audio_at) {
        AudioChunk c;
        c.sample_rate_hz = static_cast<uint32_t>(a.sample_rate_hz);
        c.channels = static_cast<uint16_t>(a.channels);
        c.first_sample = audio_at;
        for (int64_t i = audio_at * a.channels; i < until * a.channels; ++i)
          c.samples.push_back(static_cast<int16_t>(std::lround(
              std::clamp(a.samples[static_cast<size_t>(i)], -1.0f, 32767.0f / 32768.0f) *
              32768.0f)));
        audio_at = until;
        out.push_back(std::move(c));
      }
    }
  }
  for (const auto& e : take.manifest.events) {
    if (e.kind == EventKind::kMark)
      out.push_back(StreamEvent{2, m.first_frame + std::llround(e.time_s * m.rate_hz), e.label});
  }
  const int64_t last = m.first_frame + m.frame_count - 1;
  out.push_back(StreamEvent{1, last, "take stop"});
  out.push_back(End{last});
  return out;
}

int TcpListen(const std::string& host, int port, int* bound_port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw Error("socket: " + std::string(std::strerror(errno)));
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    close(fd);
    throw UsageError("host " + host + ": expected an IPv4 address");
  }
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(fd, 4) != 0) {
    const std::string e = std::strerror(errno);
    close(fd);
    throw Error(host + ":" + std::to_string(port) + ": cannot listen: " + e);
  }
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  if (bound_port) *bound_port = ntohs(a.sin_port);
  return fd;
}

int TcpAccept(int listener, const std::atomic<bool>& stop) {
  while (!stop) {
    pollfd p{listener, POLLIN, 0};
    if (poll(&p, 1, 100) > 0) {
      const int fd = accept(listener, nullptr, nullptr);
      if (fd >= 0) {
        const int one = 1;
        setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        return fd;
      }
    }
  }
  return -1;
}

int TcpConnect(const std::string& host, int port) {
  addrinfo hints{}, *res = nullptr;
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    throw Error("mks1://" + host + ":" + std::to_string(port) + ": unknown host");
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  const bool ok = fd >= 0 && connect(fd, res->ai_addr, res->ai_addrlen) == 0;
  freeaddrinfo(res);
  if (!ok) {
    if (fd >= 0) close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

bool SendAll(int fd, const std::string& bytes) {
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

}  // namespace facemo::drivers
