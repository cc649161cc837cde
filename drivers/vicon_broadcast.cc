#include "drivers/vicon_broadcast.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"

namespace facemo::drivers {
namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string Unescape(const std::string& s) {
  std::string o;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '&') {
      for (const auto& [e, c] : {std::pair<const char*, char>{"&amp;", '&'},
                                 {"&quot;", '"'},
                                 {"&lt;", '<'},
                                 {"&gt;", '>'},
                                 {"&apos;", '\''}}) {
        if (s.compare(i, std::strlen(e), e) == 0) {
          o += c;
          i += std::strlen(e) - 1;
          goto next;
        }
      }
    }
    o += s[i];
  next:;
  }
  return o;
}

// VALUE of <tag VALUE="..."/>, or "".
std::string Value(const std::string& xml, const std::string& tag) {
  const size_t a = xml.find("<" + tag);
  if (a == std::string::npos) return "";
  const size_t v = xml.find("VALUE=\"", a);
  const size_t close = xml.find('>', a);
  if (v == std::string::npos || v > close) return "";
  const size_t e = xml.find('"', v + 7);
  return e == std::string::npos ? "" : Unescape(xml.substr(v + 7, e - v - 7));
}

}  // namespace

std::string EncodeCaptureBroadcast(const CaptureBroadcast& b) {
  const std::string root = b.start ? "CaptureStart" : "CaptureStop";
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\" ?>\n<" + root;
  if (!b.start) x += " RESULT=\"" + Escape(b.result.empty() ? "SUCCESS" : b.result) + "\"";
  x += ">\n<Name VALUE=\"" + Escape(b.name) + "\"/>\n<Notes VALUE=\"" + Escape(b.notes) +
       "\"/>\n<Description VALUE=\"" + Escape(b.description) + "\"/>\n<DatabasePath VALUE=\"" +
       Escape(b.database_path) + "\"/>\n<Delay VALUE=\"" + std::to_string(b.delay_ms) +
       "\"/>\n<PacketID VALUE=\"" + std::to_string(b.packet_id) + "\"/>\n</" + root + ">\n";
  return x + std::string(1, '\0');
}

CaptureBroadcast DecodeCaptureBroadcast(const std::string& datagram, const std::string& where) {
  const std::string xml = datagram.substr(0, datagram.find('\0'));
  CaptureBroadcast b;
  const size_t start = xml.find("<CaptureStart"), stop = xml.find("<CaptureStop");
  if (start == std::string::npos && stop == std::string::npos)
    throw Error(where + ": expected a <CaptureStart> or <CaptureStop> notification");
  b.start = start != std::string::npos && (stop == std::string::npos || start < stop);
  if (!b.start) {
    const size_t r = xml.find("RESULT=\"", stop), close = xml.find('>', stop);
    if (r != std::string::npos && r < close)
      b.result = xml.substr(r + 8, xml.find('"', r + 8) - r - 8);
  }
  b.name = Value(xml, "Name");
  b.notes = Value(xml, "Notes");
  b.description = Value(xml, "Description");
  b.database_path = Value(xml, "DatabasePath");
  // Whole numbers when present (a notification may leave them out: 0).
  auto whole = [&](const char* field, double low, double high) -> double {
    const std::string text = Value(xml, field);
    double v = 0;
    if (text.empty()) return 0;
    if (!ParseNumber(text, v) || v != std::floor(v) || v < low || v > high)
      throw Error(where + ": " + field + ": expected a whole number, found '" + text + "'");
    return v;
  };
  b.delay_ms = static_cast<int>(whole("Delay", -1e9, 1e9));
  b.packet_id = static_cast<int64_t>(whole("PacketID", 0, 9e15));
  if (b.name.empty()) throw Error(where + ": the notification has no Name VALUE");
  return b;
}

void SendCaptureBroadcast(const std::string& host, int port, const CaptureBroadcast& b) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) throw Error("UDP socket: " + std::string(std::strerror(errno)));
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_BROADCAST, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    close(fd);
    throw UsageError("broadcast host " + host + ": expected an IPv4 address");
  }
  const std::string d = EncodeCaptureBroadcast(b);
  const ssize_t n = sendto(fd, d.data(), d.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  const int err = errno;
  close(fd);
  if (n != static_cast<ssize_t>(d.size()))
    throw Error(host + ":" + std::to_string(port) +
                ": cannot send the capture broadcast: " + std::strerror(err));
}

ViconTrigger ParseViconTrigger(const std::string& text) {
  const std::string expected = "--trigger " + text + ": expected vicon[:PORT][@HOST[,HOST...]]";
  ViconTrigger t;
  std::string spec = text;
  if (const size_t at = spec.find('@'); at != std::string::npos) {
    const std::string hosts = spec.substr(at + 1);
    spec = spec.substr(0, at);
    for (size_t start = 0; start <= hosts.size();) {
      const size_t comma = std::min(hosts.find(',', start), hosts.size());
      if (comma == start) throw UsageError(expected);
      t.hosts.push_back(hosts.substr(start, comma - start));
      start = comma + 1;
    }
  }
  if (spec != "vicon" && spec.rfind("vicon:", 0) != 0) throw UsageError(expected);
  double port = 30;
  if (spec != "vicon" && !ParseNumber(spec.substr(6), port))
    throw UsageError("--trigger " + text + ": expected a UDP port 1..65535 after vicon:");
  if (!(port >= 1 && port <= 65535 && port == std::floor(port)))
    throw UsageError("--trigger " + text + ": expected a UDP port 1..65535");
  t.port = static_cast<int>(port);
  return t;
}

CaptureBroadcastListener::CaptureBroadcastListener(int port,
                                                   const std::vector<std::string>& accept_from)
    : accept_names_(accept_from) {
  for (const auto& host : accept_from) {
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res);
    if (rc != 0 || res == nullptr)
      throw Error("--trigger: cannot resolve the accepted host '" + host +
                  "': " + gai_strerror(rc));
    for (addrinfo* r = res; r != nullptr; r = r->ai_next)
      accept_.push_back(reinterpret_cast<sockaddr_in*>(r->ai_addr)->sin_addr.s_addr);
    freeaddrinfo(res);
  }
  fd_ = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0) throw Error("UDP socket: " + std::string(std::strerror(errno)));
  const int one = 1;
  setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    const std::string e = std::strerror(errno);
    close(fd_);
    throw Error("UDP port " + std::to_string(port) + ": cannot listen for the capture broadcast: " +
                e + (port < 1024 ? " (ports below 1024 need root or CAP_NET_BIND_SERVICE)" : ""));
  }
  socklen_t len = sizeof a;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

CaptureBroadcastListener::~CaptureBroadcastListener() {
  if (fd_ >= 0) close(fd_);
}

std::optional<CaptureBroadcast> CaptureBroadcastListener::Next(const std::atomic<bool>& stop,
                                                               double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!stop && std::chrono::steady_clock::now() < until) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    char buf[65536];
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n <= 0) continue;
    char ip[INET_ADDRSTRLEN] = "?";
    inet_ntop(AF_INET, &from.sin_addr, ip, sizeof ip);
    const bool accepted = accept_.empty() ? (ntohl(from.sin_addr.s_addr) >> 24) == 127
                                          : std::find(accept_.begin(), accept_.end(),
                                                      from.sin_addr.s_addr) != accept_.end();
    if (!accepted) {
      bool first = false;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++refused_;
        first = refused_from_.insert(ip).second;
      }
      if (first)
        LogWarning(std::string("capture broadcast from ") + ip +
                   " refused: not an accepted host (" +
                   (accept_names_.empty() ? std::string("loopback only; --trigger vicon:PORT@HOST "
                                                        "accepts others")
                                          : "--trigger accepts " + Join(accept_names_)) +
                   "); further datagrams from it are counted in the take's manifest");
      continue;
    }
    try {
      return DecodeCaptureBroadcast(std::string(buf, static_cast<size_t>(n)),
                                    std::string("capture broadcast from ") + ip);
    } catch (const Error& e) {
      LogWarning(std::string(e.what()) + " (ignored)");
    }
  }
  return std::nullopt;
}

nlohmann::json CaptureBroadcastListener::Record() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {
      {"port", port_},
      {"accept_from", accept_names_.empty() ? std::vector<std::string>{"loopback"} : accept_names_},
      {"refused_datagrams", refused_},
      {"refused_from", std::vector<std::string>(refused_from_.begin(), refused_from_.end())}};
}

}  // namespace facemo::drivers
