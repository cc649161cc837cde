// Marker sources: every live or recorded stream behind one interface that yields mks1
// messages (drivers/mks1.h), and the pieces the rig simulator serves with: a take folder turned
// into the messages a rig would send, and TCP on loopback or the network.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/take.h"
#include "drivers/mks1.h"

namespace facemo::drivers {

enum class Pace { kRealtime, kFast };

// Seconds of the wall clock (CLOCK_REALTIME): the rig stamps send times with it, the receiver its
// receive times, so on one machine the two agree and the difference is the latency.
double WallSeconds();

class MarkerSource {
 public:
  virtual ~MarkerSource() = default;
  // The next message, nullopt when the stream has ended (END seen and the peer closed, or a file's
  // end). Returns nullopt early when `stop` becomes true. Throws facemo::Error on malformed input.
  virtual std::optional<DecodedMessage> Next(const std::atomic<bool>& stop) = 0;
  virtual std::string name() const = 0;
  int reconnects() const { return reconnects_; }
  // Set when the peer went away mid-take and came back: the source's own note for the manifest.
  std::vector<std::string> notes;

 protected:
  int reconnects_ = 0;
};

// "mks1://HOST:PORT" (TCP client; reconnects for up to reconnect_s after a disconnect),
// "replay:FILE.mks", "replay:TAKE_FOLDER". Throws facemo::UsageError for an unknown scheme.
std::unique_ptr<MarkerSource> OpenSource(const std::string& uri, Pace pace, double reconnect_s = 5);

// The messages a rig sends for a recorded take: HELLO, DESCRIBE, take start, FRAME with the audio
// of its period, take stop, END. Frame k's capture time is start_s + k / rate.
std::vector<Message> TakeToMessages(const Take& take, const std::string& rig, double start_s = 0);

// TCP helpers (IPv4). Listen returns the socket and the port bound (port 0: any free one).
int TcpListen(const std::string& host, int port, int* bound_port);
int TcpAccept(int listener, const std::atomic<bool>& stop);  // -1 when stopped
int TcpConnect(const std::string& host, int port);           // -1 when refused
bool SendAll(int fd, const std::string& bytes);              // false when the peer has gone

}  // namespace facemo::drivers
