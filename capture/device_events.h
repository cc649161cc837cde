// What the devices beside the marker stream report (docs/usb.md), as typed events. They travel
// from the USB reader threads to the capture loop through ExternalEvents, and are journalled as
// mks1 EVENT messages (docs/formats/mks1.md) whose label this codec writes and reads back: the
// journal stays an mks1 stream that any mks1 reader replays, and the label's spelling lives here
// only.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <variant>

#include "core/timecode.h"

namespace facemo::capture {

// A MIDI Time Code reader's full-frame reading. Label: "usb timecode HH:MM:SS:FF STANDARD".
struct UsbTimecodeReading {
  Timecode timecode;
};
// A device's status line (connected, lost, reconnected). Label: "usb SELECTOR: TEXT".
struct DeviceStatus {
  std::string device;  // the selector, e.g. "usb-midi:1234:5678"
  std::string text;
};
// A footswitch press: a take marker. Label: "pedal (key N)", kind mark.
struct PedalPress {
  int key = 0;
};
using DeviceEvent = std::variant<UsbTimecodeReading, DeviceStatus, PedalPress>;

// An mks1 EVENT's kind (2 mark, 3 other) and label.
struct JournalLabel {
  uint8_t kind = 3;
  std::string label;
};
JournalLabel EncodeDeviceEvent(const DeviceEvent& event);

// The device event a journalled EVENT holds: kind 3 with a "usb " label (a timecode reading, or
// a status line; a timecode label that does not parse is kept as a status line, not dropped).
// Nothing for the rig's own events and pedal marks, which the manifest keeps as events.
std::optional<DeviceEvent> DecodeDeviceEvent(uint8_t kind, const std::string& label);

}  // namespace facemo::capture
