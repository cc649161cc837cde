// The Vicon capture start/stop broadcast (Shogun, Nexus, Tracker): one UDP datagram of
// NUL-terminated XML per notification, port 30 by default (docs/formats/vicon-broadcast.md).
// facemo listens for it to start and stop a capture, and facemo-rig sends it around each take.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace facemo::drivers {

struct CaptureBroadcast {
  bool start = true;  // CaptureStart, else CaptureStop
  std::string name;   // the take's name
  std::string notes, description, database_path;
  int delay_ms = 0;
  int64_t packet_id = 0;
  std::string result;  // CaptureStop: "SUCCESS", "CANCEL", ...
};

std::string EncodeCaptureBroadcast(const CaptureBroadcast& b);
// Throws facemo::Error naming `where` for anything that is not a CaptureStart/CaptureStop.
CaptureBroadcast DecodeCaptureBroadcast(const std::string& datagram, const std::string& where);

// Sends one datagram to HOST:PORT (a unicast or broadcast address).
void SendCaptureBroadcast(const std::string& host, int port, const CaptureBroadcast& b);

// facemo-capture's --trigger: vicon[:PORT][@HOST[,HOST...]] (port 30 by default; no hosts:
// loopback only). Throws facemo::UsageError naming the text and what was expected.
struct ViconTrigger {
  int port = 30;
  std::vector<std::string> hosts;
};
ViconTrigger ParseViconTrigger(const std::string& text);

// A UDP socket bound to PORT on all interfaces that believes only the hosts it is given: the
// broadcast starts and stops takes, and anything on a studio network can send one.
class CaptureBroadcastListener {
 public:
  // accept_from: host names or IPv4 addresses (resolved now; an unknown one is an error); empty:
  // loopback only (127.0.0.0/8).
  explicit CaptureBroadcastListener(int port, const std::vector<std::string>& accept_from = {});
  ~CaptureBroadcastListener();
  int port() const { return port_; }
  // The next well-formed notification from an accepted host; nullopt when `stop` is set or the
  // timeout passes. Bad datagrams, and datagrams from other hosts, are reported (LogWarning,
  // once per sender) and skipped: a stray packet never starts or stops a capture.
  std::optional<CaptureBroadcast> Next(const std::atomic<bool>& stop, double timeout_s = 1e9);
  // What was refused so far (safe from another thread): {"accept_from": [...],
  // "refused_datagrams": N, "refused_from": [addresses]} for the take's manifest.
  nlohmann::json Record() const;

 private:
  int fd_ = -1;
  int port_ = 0;
  std::vector<std::string> accept_names_;
  std::vector<uint32_t> accept_;  // network order; empty: loopback
  mutable std::mutex mutex_;
  int64_t refused_ = 0;
  std::set<std::string> refused_from_;
};

}  // namespace facemo::drivers
