// The QTM RT server side of facemo-rig --protocol qtm (docs/formats/qtm-rt.md, "What facemo-rig
// serves"): one client per call, so that the rig serves several at once, each with its own stream
// state. Answers the commands Qualisys' C++ SDK sends as QTM answers them: Version (1.23 to 1.25,
// "Version NOT supported" otherwise), ByteOrder, QTMVersion, GetState (an event packet),
// GetParameters, GetCurrentFrame, TakeControl / ReleaseControl, StreamFrames with its rate
// (AllFrames, Frequency:N, FrequencyDivisor:N) and components (3D, 3DRes, 3DNoLabels,
// 3DNoLabelsRes, Analog, Timecode), and StreamFrames Stop, also while streaming. A take is an RT
// from file: "RT from file started", its frames, "RT from file stopped", NoMoreData; the next take
// starts when the client asks for frames again (no second greeting). A malformed client packet
// closes that client only.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "drivers/rig_serve.h"

namespace facemo::drivers {

// Serves the takes, in order, to the client on `fd` until the last take has ended, the client
// leaves or misbehaves, or `stop` is set; closes fd. `notify(start, take_id)` runs around each
// take (the Vicon broadcast). `who` names the client in the log.
void ServeQtmClient(int fd, const std::string& who, const std::vector<std::filesystem::path>& takes,
                    const RigServeOptions& options, const std::atomic<bool>& stop,
                    const std::function<void(bool, const std::string&)>& notify);

// The protocol versions served: 1.23, 1.24 and 1.25 (the data packets facemo writes are those
// of 1.25, which 1.23 and 1.24 share). "Version 1.25" -> 25; -1 when not served.
int QtmServedMinorVersion(const std::string& command);

}  // namespace facemo::drivers
