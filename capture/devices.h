// The USB devices facemo-capture records beside the marker stream (docs/usb.md): a MIDI Time Code
// source (--timecode usb-midi[:VID:PID]) and a footswitch (--pedal usb-hid[:VID:PID]), each read
// through libusb on its own thread, their events placed on the frames through ExternalEvents.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "capture/capture.h"
#include "drivers/usb.h"

namespace facemo::capture {

// The readers for the devices asked for ("" = none), not yet started. Throws
// facemo::UsageError for a selector of the wrong kind, facemo::Error when a device is missing.
std::vector<std::unique_ptr<drivers::UsbInputReader>> OpenUsbDevices(const std::string& timecode,
                                                                     const std::string& pedal_spec,
                                                                     ExternalEvents& external);

}  // namespace facemo::capture
