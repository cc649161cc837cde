// The Vicon capture start/stop broadcast (Shogun, Nexus, Tracker): one UDP datagram of
// NUL-terminated XML per notification, port 30 by default (docs/formats/vicon-broadcast.md).
// facemo listens for it to start and stop a capture, and facemo-rig sends it around each take.
#pragma once

#include <atomic>
#include <optional>
#include <string>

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

// A UDP socket bound to PORT on all interfaces.
class CaptureBroadcastListener {
 public:
  explicit CaptureBroadcastListener(int port);
  ~CaptureBroadcastListener();
  int port() const { return port_; }
  // The next well-formed notification; nullopt when `stop` is set or the timeout passes. Bad
  // datagrams are reported (LogWarning) and skipped: a stray packet never stops a capture.
  std::optional<CaptureBroadcast> Next(const std::atomic<bool>& stop, double timeout_s = 1e9);

 private:
  int fd_ = -1;
  int port_ = 0;
};

}  // namespace facemo::drivers
