// Network and USB input: mks1 messages, QTM RT packets and data components, QTM parameter XML,
// the Vicon capture broadcast, USB-MIDI event packets (MTC) and HID reports (pedal).
#include "drivers/mks1.h"
#include "drivers/qtm.h"
#include "drivers/usb.h"
#include "drivers/vicon_broadcast.h"
#include "tests/fuzz/fuzz_util.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facemo;
  using namespace facemo::drivers;
  fuzz::ExpectErrorOrSuccess([&] {
    Mks1Decoder d("fuzz");
    d.Feed(data, size);
    while (d.Next()) {
    }
  });
  fuzz::ExpectErrorOrSuccess([&] {
    QtmReader r("fuzz");
    r.Feed(data, size);
    while (auto p = r.Next())
      if (p->type == kQtmData) DecodeQtmData(p->body, "fuzz");
  });
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::ExpectErrorOrSuccess([&] { DecodeQtmData(text, "fuzz"); });
  fuzz::ExpectErrorOrSuccess([&] { ParseQtmParameters(text, "fuzz"); });
  fuzz::ExpectErrorOrSuccess([&] { DecodeCaptureBroadcast(text, "fuzz"); });
  MtcDecoder mtc;
  for (size_t i = 0; i + 3 < size; i += 4) mtc.FeedUsbMidiPacket(data + i, 0.0);
  mtc.Take();
  PedalDecoder pedal;
  for (size_t i = 0; i + 7 < size; i += 8) pedal.Feed(data + i, 8);
  return 0;
}
