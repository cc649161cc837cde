// Network and USB input: mks1 messages, QTM RT packets and data components, QTM parameter XML,
// the Vicon capture broadcast, USB-MIDI event packets (MTC) and HID reports (pedal).
// The mks1 decoder sees the input twice: as it is, and with every message's CRC made right, so
// that mutations reach the payload decoding behind the CRC check.
#include <cstring>
#include <string>

#include "drivers/mks1.h"
#include "drivers/qtm.h"
#include "drivers/usb.h"
#include "drivers/vicon_broadcast.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

// The input with the CRC of each whole message (16-byte header, payload, CRC) after the 8-byte
// stream header recomputed; a message running past the end is left as it is.
std::string WithCrcsFixed(const uint8_t* data, size_t size) {
  std::string s(reinterpret_cast<const char*>(data), size);
  size_t at = 8;
  while (at + 16 <= s.size()) {
    uint32_t length;
    std::memcpy(&length, s.data() + at, 4);
    if (length > s.size() - at - 16 || s.size() - at - 16 - length < 4) break;
    const uint32_t crc = facemo::drivers::Mks1Crc(s.data() + at, 16 + length);
    std::memcpy(s.data() + at + 16 + length, &crc, 4);
    at += 16 + length + 4;
  }
  return s;
}

}  // namespace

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
    const std::string fixed = WithCrcsFixed(data, size);
    Mks1Decoder d("fuzz");
    d.Feed(fixed.data(), fixed.size());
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
