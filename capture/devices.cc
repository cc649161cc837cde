#include "capture/devices.h"

#include "core/error.h"
#include "core/log.h"
#include "core/timecode.h"

namespace facemo::capture {

std::vector<std::unique_ptr<drivers::UsbInputReader>> OpenUsbDevices(const std::string& timecode,
                                                                     const std::string& pedal_spec,
                                                                     ExternalEvents& external) {
  std::vector<std::unique_ptr<drivers::UsbInputReader>> usb;
  auto status_fn = [&](const std::string& which) {
    return [&external, which](const std::string& line, double t) {
      external.Push(DeviceStatus{which, line}, t);
      LogInfo(which + ": " + line);
    };
  };
  auto mtc = std::make_shared<drivers::MtcDecoder>();
  if (!timecode.empty()) {
    const auto sel = drivers::UsbSelector::Parse(timecode);
    if (sel.kind != drivers::UsbSelector::Kind::kMidi)
      throw UsageError("--timecode " + timecode + ": expected usb-midi[:VID:PID]");
    usb.push_back(std::make_unique<drivers::UsbInputReader>(
        sel,
        [&external, mtc](const uint8_t* d, int n, double t) {
          for (int i = 0; i + 3 < n; i += 4) mtc->FeedUsbMidiPacket(d + i, t);
          for (const auto& r : mtc->Take())
            external.Push(UsbTimecodeReading{r.timecode}, r.host_time_s);
        },
        status_fn(sel.ToString())));
  }
  if (!pedal_spec.empty()) {
    const auto sel = drivers::UsbSelector::Parse(pedal_spec);
    if (sel.kind != drivers::UsbSelector::Kind::kHidKeyboard)
      throw UsageError("--pedal " + pedal_spec + ": expected usb-hid[:VID:PID]");
    auto pedal = std::make_shared<drivers::PedalDecoder>();
    usb.push_back(std::make_unique<drivers::UsbInputReader>(
        sel,
        [&external, pedal](const uint8_t* d, int n, double t) {
          for (auto key : pedal->Feed(d, n)) external.Push(PedalPress{key}, t);
        },
        status_fn(sel.ToString())));
  }
  return usb;
}

}  // namespace facemo::capture
