#include "drivers/qtm_server.h"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/take.h"
#include "drivers/qtm.h"
#include "drivers/sources.h"

namespace facemo::drivers {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::vector<std::string> Words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

// What a StreamFrames or GetCurrentFrame command asks for.
struct StreamRequest {
  int every = 1;  // send every Nth frame (FrequencyDivisor, or Frequency against the take's rate)
  std::vector<uint32_t> points;  // marker components, in the order asked
  bool analog = false, timecode = false;
};

// Components; "" when they parse, else what is wrong.
std::string ParseComponents(const std::vector<std::string>& words, size_t from, StreamRequest* r) {
  for (size_t i = from; i < words.size(); ++i) {
    const std::string w = Lower(words[i]);
    if (w == "3d")
      r->points.push_back(kQtm3d);
    else if (w == "3dres")
      r->points.push_back(kQtm3dRes);
    else if (w == "3dnolabels")
      r->points.push_back(kQtm3dNoLabels);
    else if (w == "3dnolabelsres")
      r->points.push_back(kQtm3dNoLabelsRes);
    else if (w == "analog")
      r->analog = true;
    else if (w == "timecode")
      r->timecode = true;
    else
      return "component " + words[i] +
             " is not served (3D, 3DRes, 3DNoLabels, 3DNoLabelsRes, "
             "Analog, Timecode)";
  }
  if (r->points.empty() && !r->analog && !r->timecode) return "no component";
  return "";
}

// "StreamFrames AllFrames|Frequency:N|FrequencyDivisor:N [UDP...] COMPONENTS".
std::string ParseStreamFrames(const std::vector<std::string>& words, double rate_hz,
                              StreamRequest* r) {
  if (words.size() < 3) return "expected a rate and components";
  const std::string rate = Lower(words[1]);
  double n = 0;
  if (rate == "allframes") {
    r->every = 1;
  } else if (rate.rfind("frequencydivisor:", 0) == 0 && ParseNumber(rate.substr(17), n) && n >= 1 &&
             n == std::floor(n)) {
    r->every = static_cast<int>(n);
  } else if (rate.rfind("frequency:", 0) == 0 && ParseNumber(rate.substr(10), n) && n > 0) {
    r->every = std::max(1, static_cast<int>(std::lround(rate_hz / n)));
  } else {
    return "rate " + words[1] + " (expected AllFrames, Frequency:N or FrequencyDivisor:N)";
  }
  if (Lower(words[2]).rfind("udp", 0) == 0)
    return "UDP streaming is not served by facemo-rig (TCP only)";
  return ParseComponents(words, 2, r);
}

// One client's connection: its packets in, its answers out.
class Client {
 public:
  Client(int fd, std::string who, const std::atomic<bool>& stop)
      : fd_(fd), who_(std::move(who)), stop_(stop), reader_(who_) {}

  bool Send(uint32_t type, const std::string& body) {
    return SendAll(fd_, EncodeQtmPacket(type, body));
  }
  bool SendRaw(const std::string& packet) { return SendAll(fd_, packet); }
  bool Say(const std::string& text) { return Send(kQtmCommand, QtmString(text)); }
  bool Refuse(const std::string& text) { return Send(kQtmError, QtmString(text)); }
  bool Event(uint8_t e) { return Send(kQtmEvent, std::string(1, static_cast<char>(e))); }

  // The next command; nullopt when none came within timeout_ms. Sets gone_ when the client left
  // or sent a packet that is not one (then it is closed: one bad client never stops the rig).
  std::optional<std::string> NextCommand(int timeout_ms) {
    while (!gone_ && !stop_) {
      try {
        if (auto p = reader_.Next()) {
          if (p->type != kQtmCommand) continue;  // clients send commands only
          return p->body.substr(0, p->body.find('\0'));
        }
      } catch (const Error& e) {
        LogWarning(std::string(e.what()) + ": closing this client, serving the others");
        gone_ = true;
        return std::nullopt;
      }
      pollfd p{fd_, POLLIN, 0};
      const int ready = poll(&p, 1, timeout_ms);
      if (ready <= 0) return std::nullopt;
      char buf[4096];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        gone_ = true;
        return std::nullopt;
      }
      reader_.Feed(buf, static_cast<size_t>(n));
    }
    return std::nullopt;
  }
  bool gone() const { return gone_ || stop_; }
  void Leave() { gone_ = true; }

 private:
  int fd_;
  std::string who_;
  const std::atomic<bool>& stop_;
  QtmReader reader_;
  bool gone_ = false;
};

// A frame of the take as the request asks for it.
QtmFrame MakeFrame(const Take& take, int64_t f, double start, const StreamRequest& r,
                   int64_t* audio_at) {
  const auto& m = take.markers;
  QtmFrame q;
  q.timestamp_us = static_cast<int64_t>(std::llround((start + f / m.rate_hz) * 1e6));
  q.frame_number = static_cast<uint32_t>(m.first_frame + f);
  q.point_components = r.points;
  q.labelled.resize(static_cast<size_t>(m.marker_count()) * 4);
  for (int k = 0; k < m.marker_count(); ++k) {
    float* p = &q.labelled[static_cast<size_t>(k) * 4];
    const size_t s = m.sample_index(f, k);
    if (SampleHasPosition(m.flags[s])) {
      const auto pos = m.position(f, k);
      p[0] = pos.x(), p[1] = pos.y(), p[2] = pos.z(), p[3] = std::max(m.residuals_mm[s], 0.0f);
    } else {
      p[0] = p[1] = p[2] = std::numeric_limits<float>::quiet_NaN(), p[3] = -1;
    }
  }
  if (r.timecode && take.manifest.timecode) {
    const int sub = take.manifest.timecode->subframes_per_frame;
    const Timecode t = Timecode::FromFrameNumber(take.manifest.timecode->ToFrameNumber() + f / sub,
                                                 take.manifest.timecode->standard);
    q.timecode = QtmTimecode{t.hours, t.minutes, t.seconds, t.frames, static_cast<int>(f % sub)};
  }
  if (r.analog && take.audio) {
    const auto& a = *take.audio;
    const auto until = std::min<int64_t>(
        a.frame_count(),
        static_cast<int64_t>(std::llround((f + 1) * a.sample_rate_hz / m.rate_hz)));
    q.has_analog = true;
    q.analog_first_sample = static_cast<uint32_t>(*audio_at);
    for (int64_t i = *audio_at; i < until; ++i)
      q.analog.push_back(a.samples[static_cast<size_t>(i * a.channels)]);
    *audio_at = std::max(*audio_at, until);
  }
  return q;
}

// Answers one command that is not StreamFrames. False when the client has gone.
bool Answer(Client& c, const std::string& command, const Take& take, bool streaming, bool* master) {
  const auto words = Words(command);
  const std::string verb = words.empty() ? "" : Lower(words[0]);
  const auto& m = take.markers;
  if (verb == "version") {
    const int minor = QtmServedMinorVersion(command);
    return minor < 0 ? c.Refuse("Version NOT supported")
                     : c.Say("Version set to 1." + std::to_string(minor));
  }
  if (verb == "byteorder") return c.Say("Byte order is little endian");
  if (verb == "qtmversion") return c.Say("QTM Version is facemo-rig (simulator)");
  if (verb == "getstate")
    return c.Event(streaming ? kQtmEventRtFromFileStarted : kQtmEventConnected);
  if (verb == "takecontrol") {
    const bool was = *master;
    *master = true;
    return c.Say(was ? "You are already master" : "You are now master");
  }
  if (verb == "releasecontrol") {
    const bool was = *master;
    *master = false;
    return c.Say(was ? "You are now a regular client" : "You are already a regular client");
  }
  if (verb == "getparameters") {
    static const char* const kServed[] = {"all", "general", "3d", "analog"};
    if (words.size() < 2) return c.Refuse("GetParameters: expected General, 3D, Analog or All");
    for (size_t i = 1; i < words.size(); ++i)
      if (std::find(std::begin(kServed), std::end(kServed), Lower(words[i])) == std::end(kServed))
        return c.Refuse("GetParameters: " + words[i] +
                        " is not served (General, 3D, Analog or All)");
    std::string calibrated = take.manifest.created_utc.substr(0, 19);
    std::replace(calibrated.begin(), calibrated.end(), 'T', ' ');
    return c.Send(kQtmXml,
                  QtmString(QtmParametersXml(
                      m.rate_hz, m.labels, take.audio ? take.audio->sample_rate_hz : 0,
                      std::vector<std::string>(words.begin() + 1, words.end()), calibrated)));
  }
  if (verb == "getcurrentframe") {
    StreamRequest r;
    const std::string bad = ParseComponents(words, 1, &r);
    if (!bad.empty()) return c.Refuse("GetCurrentFrame: " + bad);
    int64_t audio_at = 0;
    return c.SendRaw(EncodeQtmData(MakeFrame(take, 0, WallSeconds(), r, &audio_at)));
  }
  return c.Refuse("Parse error");
}

}  // namespace

int QtmServedMinorVersion(const std::string& command) {
  const auto words = Words(command);
  if (words.size() != 2) return -1;
  const std::string& v = words[1];
  if (v.rfind("1.", 0) != 0) return -1;
  const std::string minor = v.substr(2);
  if (minor.empty() || minor.size() > 2 ||
      !std::all_of(minor.begin(), minor.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    return -1;
  int64_t n = 0;
  if (!ParseInteger(minor, n)) return -1;
  return n >= 23 && n <= 25 ? static_cast<int>(n) : -1;
}

void ServeQtmClient(int fd, const std::string& who, const std::vector<std::filesystem::path>& takes,
                    const RigServeOptions& o, const std::atomic<bool>& stop,
                    const std::function<void(bool, const std::string&)>& notify) {
  Client c(fd, who, stop);
  bool master = false;
  if (!c.Say("QTM RT Interface connected")) c.Leave();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> jitter(0, o.jitter_ms / 1000.0);
  for (size_t t = 0; t < takes.size() && !c.gone(); ++t) {
    const Take take = ReadTakeFolder(takes[t]);
    const auto& m = take.markers;
    notify(true, take.manifest.take_id);
    bool started = false;  // "RT from file started" sent for this take
    int64_t f = 0, audio_at = 0;
    double start = 0;
    StreamRequest request;
    bool streaming = false;
    while (!c.gone() && f < m.frame_count) {
      // Commands: waited for while idle, polled between frames while streaming.
      while (!c.gone()) {
        const auto command = c.NextCommand(streaming ? 0 : 100);
        if (!command) {
          if (streaming) break;
          continue;
        }
        const auto words = Words(*command);
        if (!words.empty() && Lower(words[0]) == "streamframes") {
          if (words.size() == 2 && Lower(words[1]) == "stop") {
            streaming = false;  // QTM does not answer it
            continue;
          }
          StreamRequest r;
          const std::string bad = ParseStreamFrames(words, m.rate_hz, &r);
          if (!bad.empty()) {
            if (!c.Refuse("StreamFrames: " + bad)) c.Leave();
            continue;
          }
          request = r;
          streaming = true;
          if (!started) {
            if (!c.Event(kQtmEventRtFromFileStarted)) c.Leave();
            started = true;
          }
          start = WallSeconds() - f / m.rate_hz;
          break;
        }
        if (!Answer(c, *command, take, streaming, &master)) c.Leave();
      }
      if (c.gone() || !streaming) continue;
      if (o.realtime) {
        const double due = start + f / m.rate_hz + jitter(rng);
        while (!stop && WallSeconds() < due)
          std::this_thread::sleep_for(
              std::chrono::duration<double>(std::min(0.005, due - WallSeconds())));
      }
      if (f == o.stall_at) std::this_thread::sleep_for(std::chrono::milliseconds(o.stall_ms));
      const int64_t index = f++;
      if (index % request.every != 0) continue;
      if (o.drop_every > 0 && index % o.drop_every == o.drop_every - 1) continue;
      std::string bytes = EncodeQtmData(MakeFrame(take, index, start, request, &audio_at));
      if (index == o.malformed_at) {
        const uint32_t bad = 0x7fffffff;  // a component size far past the packet
        std::memcpy(&bytes[8 + 16], &bad, 4);
      }
      if (!SendAll(fd, bytes)) c.Leave();
    }
    if (!c.gone() && started &&
        !(c.Event(kQtmEventRtFromFileStopped) && c.Send(kQtmNoMoreData, "")))
      c.Leave();
    notify(false, take.manifest.take_id);
  }
  // Let the client read to the end before closing.
  shutdown(fd, SHUT_WR);
  char drain[256];
  pollfd p{fd, POLLIN, 0};
  while (!stop && poll(&p, 1, 2000) > 0 && recv(fd, drain, sizeof drain, 0) > 0) {
  }
  close(fd);
}

}  // namespace facemo::drivers
