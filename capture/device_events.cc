#include "capture/device_events.h"

#include "core/error.h"

namespace facemo::capture {
namespace {

constexpr uint8_t kMark = 2, kOther = 3;
const std::string kUsb = "usb ";
const std::string kUsbTimecode = "usb timecode ";

std::optional<UsbTimecodeReading> ParseReading(const std::string& text) {
  const auto space = text.find(' ');
  if (space == std::string::npos) return std::nullopt;
  const auto standard = TimecodeStandardFromName(text.substr(space + 1));
  if (!standard) return std::nullopt;
  try {
    return UsbTimecodeReading{Timecode::Parse(text.substr(0, space), *standard)};
  } catch (const Error&) {
    return std::nullopt;
  }
}

}  // namespace

JournalLabel EncodeDeviceEvent(const DeviceEvent& event) {
  if (const auto* r = std::get_if<UsbTimecodeReading>(&event)) {
    return {kOther, kUsbTimecode + r->timecode.ToString() + " " +
                        TimecodeStandardName(r->timecode.standard)};
  }
  if (const auto* s = std::get_if<DeviceStatus>(&event)) {
    return {kOther, kUsb + s->device + ": " + s->text};
  }
  return {kMark, "pedal (key " + std::to_string(std::get<PedalPress>(event).key) + ")"};
}

std::optional<DeviceEvent> DecodeDeviceEvent(uint8_t kind, const std::string& label) {
  if (kind != kOther || label.rfind(kUsb, 0) != 0) return std::nullopt;
  if (label.rfind(kUsbTimecode, 0) == 0) {
    if (auto r = ParseReading(label.substr(kUsbTimecode.size()))) return *r;
  }
  const std::string rest = label.substr(kUsb.size());
  const auto colon = rest.find(": ");
  if (colon == std::string::npos) return DeviceStatus{"", rest};
  return DeviceStatus{rest.substr(0, colon), rest.substr(colon + 2)};
}

}  // namespace facemo::capture
