// The take folder from a capture journal (capture.h's Capture at its end, and Recover after a
// crash): the journal read back in two passes (journal damage kept as a note), the audio chunks
// put in place, the stream and device events placed on the frames, the take's timecode (the
// rig's, else the USB reader's), the Broadcast WAV reference, the manifest's capture record; the
// folder is written beside the journal and renamed into place.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "capture/capture.h"

namespace facemo::capture {

// partial: SESSION/TAKE.partial holding journal.mks; folder: SESSION/TAKE. stats: what the
// receiving side measured (frames, drops and labelled share are recounted from the journal).
// notes go into take.json's capture.notes, trigger (if not null) into capture.trigger.
CaptureStats Finalise(const std::filesystem::path& partial, const std::filesystem::path& folder,
                      CaptureStats stats, const std::vector<std::string>& notes,
                      const std::filesystem::path& video, const nlohmann::json& trigger);

}  // namespace facemo::capture
