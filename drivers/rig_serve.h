// How facemo-rig serves a client (drivers/mks1_server.h, drivers/qtm_server.h): the pace and the
// faults asked for on its command line.
#pragma once

namespace facemo::drivers {

struct RigServeOptions {
  bool realtime = true;  // the recorded pace; false: as fast as the client reads
  // Faults: never send every Nth frame; random extra delay up to jitter_ms; a stall of stall_ms at
  // frame index stall_at; a corrupt message at malformed_at; mks1 only: close the connection at
  // disconnect_at (the rig goes on, a client that reconnects gets the frames from then on).
  int drop_every = 0, stall_at = -1, stall_ms = 0, malformed_at = -1, disconnect_at = -1;
  double jitter_ms = 0;
};

}  // namespace facemo::drivers
