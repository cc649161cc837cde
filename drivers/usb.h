// USB devices through libusb: a USB-MIDI class timecode reader (MIDI Time Code full
// frames and quarter frames from the MIDI-streaming bulk IN endpoint; Tentacle Sync E and any
// class-compliant MIDI interface) and a HID boot-keyboard footswitch (take marks). Each reads its
// IN endpoint on a thread of its own, stamps what arrives with the host's wall clock, survives
// unplugging (reported, reopened when the device comes back), stalls (cleared) and timeouts.
// docs/usb.md; tested against real libusb with devices emulated by umockdev.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/timecode.h"

namespace facemo::drivers {

// "usb-midi", "usb-midi:VID:PID", "usb-hid:0c45:7403" (hex ids).
struct UsbSelector {
  enum class Kind { kMidi, kHidKeyboard } kind = Kind::kMidi;
  int vendor = -1, product = -1;                      // -1: any device of the kind
  static UsbSelector Parse(const std::string& text);  // throws facemo::UsageError
  std::string ToString() const;
};

// MIDI Time Code from MIDI bytes. Full-frame SysEx (F0 7F 7F 01 01 hh mm ss ff F7) sets the time
// at once; eight quarter frames (F1 0n, pieces 0..7) complete one, which by convention describes
// the moment two frames before the last piece arrived: the decoder adds those two frames.
class MtcDecoder {
 public:
  struct Reading {
    Timecode timecode;
    double host_time_s = 0;  // when the completing byte arrived
    bool full_frame = false;
  };
  // One USB-MIDI event packet (4 bytes: cable << 4 | CIN, then up to 3 MIDI bytes).
  void FeedUsbMidiPacket(const uint8_t packet[4], double host_time_s);
  void FeedMidiByte(uint8_t byte, double host_time_s);
  std::vector<Reading> Take();  // readings since the last call

 private:
  std::vector<uint8_t> sysex_;
  bool in_sysex_ = false;
  int expect_quarter_ = -1;  // awaiting the data byte of F1
  uint8_t pieces_[8] = {};
  int have_ = 0;  // bitmask of pieces seen in order since piece 0
  std::vector<Reading> out_;
};

// Pedal presses from 8-byte boot-keyboard reports: a key code that appears is a press.
class PedalDecoder {
 public:
  // Returns the key codes newly pressed in this report.
  std::vector<uint8_t> Feed(const uint8_t* report, int bytes);

 private:
  std::vector<uint8_t> down_;
};

// Reads the IN endpoint of the first matching device on a thread; on_data gets each transfer
// with its host time, on_status a line for every connect, unplug, stall and reconnect.
class UsbInputReader {
 public:
  using DataFn = std::function<void(const uint8_t* data, int bytes, double host_time_s)>;
  using StatusFn = std::function<void(const std::string& line, double host_time_s)>;
  UsbInputReader(UsbSelector selector, DataFn on_data, StatusFn on_status);
  ~UsbInputReader();
  // Throws facemo::Error naming the selector when no such device is attached now.
  void Start();
  void Stop();
  bool connected() const { return connected_; }

 private:
  void Run();
  UsbSelector selector_;
  DataFn on_data_;
  StatusFn on_status_;
  std::atomic<bool> stop_{false}, connected_{false};
  std::thread thread_;
  struct Impl;
  Impl* impl_ = nullptr;
};

}  // namespace facemo::drivers
