// The mks1 server side of facemo-rig (docs/formats/mks1.md): a session's takes to one client, in
// order, at the recorded pace or as fast as the client reads, with the faults asked for.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "drivers/rig_serve.h"

namespace facemo::drivers {

// Serves the takes to the client on `fd` until the last has ended, the client has gone or `stop`
// is set, then closes the connection. The disconnect fault closes it and accepts the next client
// on `listener`, which gets the take from then on. `notify(start, take_id)` runs around each take.
void ServeMks1Client(int fd, int listener, const std::vector<std::filesystem::path>& takes,
                     const RigServeOptions& options, const std::atomic<bool>& stop,
                     const std::function<void(bool, const std::string&)>& notify);

}  // namespace facemo::drivers
