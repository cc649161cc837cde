#include "drivers/usb.h"

#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/error.h"
#include "drivers/sources.h"

namespace facemo::drivers {
namespace {

TimecodeStandard MtcRate(int bits) {
  switch (bits & 3) {
    case 0:
      return TimecodeStandard::k24;
    case 1:
      return TimecodeStandard::k25;
    case 2:
      return TimecodeStandard::k2997Drop;
    default:
      return TimecodeStandard::k30;
  }
}

std::string Hex4(int v) {
  char b[8];
  std::snprintf(b, sizeof b, "%04x", v & 0xffff);
  return b;
}

}  // namespace

UsbSelector UsbSelector::Parse(const std::string& text) {
  UsbSelector s;
  std::string rest;
  if (text.rfind("usb-midi", 0) == 0) {
    s.kind = Kind::kMidi;
    rest = text.substr(8);
  } else if (text.rfind("usb-hid", 0) == 0) {
    s.kind = Kind::kHidKeyboard;
    rest = text.substr(7);
  } else {
    throw UsageError("'" + text + "': expected usb-midi[:VID:PID] or usb-hid[:VID:PID]");
  }
  if (!rest.empty()) {
    unsigned v = 0, p = 0;
    char extra = 0;
    if (std::sscanf(rest.c_str(), ":%x:%x%c", &v, &p, &extra) != 2 || v > 0xffff || p > 0xffff)
      throw UsageError("'" + text + "': expected VID:PID as hexadecimal, e.g. usb-hid:0c45:7403");
    s.vendor = static_cast<int>(v), s.product = static_cast<int>(p);
  }
  return s;
}

std::string UsbSelector::ToString() const {
  std::string s = kind == Kind::kMidi ? "usb-midi" : "usb-hid";
  if (vendor >= 0) s += ":" + Hex4(vendor) + ":" + Hex4(product);
  return s;
}

void MtcDecoder::FeedUsbMidiPacket(const uint8_t p[4], double t) {
  static const int kBytes[16] = {0, 0, 2, 3, 3, 1, 2, 3, 3, 3, 3, 3, 2, 2, 3, 1};
  const int n = kBytes[p[0] & 0x0f];
  for (int i = 0; i < n; ++i) FeedMidiByte(p[1 + i], t);
}

void MtcDecoder::FeedMidiByte(uint8_t b, double t) {
  if (b == 0xF0) {
    in_sysex_ = true;
    sysex_.assign(1, b);
    return;
  }
  if (in_sysex_) {
    if (b == 0xF7) {
      in_sysex_ = false;
      // F0 7F <device> 01 01 hh mm ss ff F7: a full-frame message.
      if (sysex_.size() == 9 && sysex_[1] == 0x7F && sysex_[3] == 0x01 && sysex_[4] == 0x01) {
        Reading r;
        r.timecode.standard = MtcRate(sysex_[5] >> 5);
        r.timecode.hours = sysex_[5] & 0x1f;
        r.timecode.minutes = sysex_[6] & 0x3f;
        r.timecode.seconds = sysex_[7] & 0x3f;
        r.timecode.frames = sysex_[8] & 0x1f;
        r.host_time_s = t;
        r.full_frame = true;
        out_.push_back(r);
        have_ = 0;
      }
      return;
    }
    if (b & 0x80) {  // a status byte ends the SysEx without F7: dropped
      in_sysex_ = false;
    } else {
      if (sysex_.size() < 64) sysex_.push_back(b);
      return;
    }
  }
  if (b == 0xF1) {
    expect_quarter_ = 1;
    return;
  }
  if (expect_quarter_ < 0 || (b & 0x80)) {
    expect_quarter_ = -1;
    return;
  }
  expect_quarter_ = -1;
  const int piece = (b >> 4) & 7;
  pieces_[piece] = b & 0x0f;
  if (piece == 0)
    have_ = 1;
  else if (have_ == (1 << piece) - 1)
    have_ |= 1 << piece;
  else
    have_ = 0;  // out of order (or running backwards): start again at piece 0
  if (piece == 7 && have_ == 0xff) {
    Reading r;
    r.timecode.standard = MtcRate(pieces_[7] >> 1);
    r.timecode.frames = pieces_[0] | ((pieces_[1] & 1) << 4);
    r.timecode.seconds = pieces_[2] | ((pieces_[3] & 3) << 4);
    r.timecode.minutes = pieces_[4] | ((pieces_[5] & 3) << 4);
    r.timecode.hours = pieces_[6] | ((pieces_[7] & 1) << 4);
    try {
      // The eight pieces took two frames to send; the time they spell is two frames old.
      r.timecode = Timecode::FromFrameNumber(r.timecode.ToFrameNumber() + 2, r.timecode.standard);
      r.host_time_s = t;
      out_.push_back(r);
    } catch (const Error&) {
      // an impossible label (e.g. a dropped frame number in drop-frame): not a reading
    }
    have_ = 0;
  }
}

std::vector<MtcDecoder::Reading> MtcDecoder::Take() {
  std::vector<Reading> r;
  r.swap(out_);
  return r;
}

std::vector<uint8_t> PedalDecoder::Feed(const uint8_t* report, int bytes) {
  std::vector<uint8_t> now, pressed;
  for (int i = 2; i < std::min(bytes, 8); ++i)
    if (report[i] > 3) now.push_back(report[i]);  // 0 none, 1..3 error codes
  for (uint8_t k : now)
    if (std::find(down_.begin(), down_.end(), k) == down_.end()) pressed.push_back(k);
  down_ = now;
  return pressed;
}

struct UsbInputReader::Impl {
  libusb_context* ctx = nullptr;
  libusb_device_handle* handle = nullptr;
  int interface = -1;
  uint8_t endpoint = 0;
  int packet = 64;
  bool interrupt = false;
  std::string name;
};

UsbInputReader::UsbInputReader(UsbSelector selector, DataFn on_data, StatusFn on_status)
    : selector_(selector), on_data_(std::move(on_data)), on_status_(std::move(on_status)) {}

UsbInputReader::~UsbInputReader() {
  Stop();
  if (impl_) {
    if (impl_->handle) {
      libusb_release_interface(impl_->handle, impl_->interface);
      libusb_close(impl_->handle);
    }
    if (impl_->ctx) libusb_exit(impl_->ctx);
    delete impl_;
  }
}

namespace {

// Opens the first device matching `s` with a fitting interface; false when there is none.
bool OpenDevice(const UsbSelector& s, libusb_context* ctx, libusb_device_handle** out, int* iface,
                uint8_t* endpoint, int* packet, bool* interrupt, std::string* name) {
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  bool found = false;
  for (ssize_t i = 0; i < n && !found; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
    if (s.vendor >= 0 && (d.idVendor != s.vendor || d.idProduct != s.product)) continue;
    libusb_config_descriptor* config = nullptr;
    if (libusb_get_active_config_descriptor(list[i], &config) != 0 &&
        libusb_get_config_descriptor(list[i], 0, &config) != 0)
      continue;
    for (int k = 0; k < config->bNumInterfaces && !found; ++k) {
      if (config->interface[k].num_altsetting < 1) continue;
      const libusb_interface_descriptor& a = config->interface[k].altsetting[0];
      const bool midi = a.bInterfaceClass == LIBUSB_CLASS_AUDIO && a.bInterfaceSubClass == 3;
      const bool keyboard = a.bInterfaceClass == LIBUSB_CLASS_HID && a.bInterfaceProtocol == 1;
      if (!(s.kind == UsbSelector::Kind::kMidi ? midi : keyboard)) continue;
      for (int e = 0; e < a.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = a.endpoint[e];
        const int type = ep.bmAttributes & 3;
        if (!(ep.bEndpointAddress & LIBUSB_ENDPOINT_IN)) continue;
        if (type != LIBUSB_TRANSFER_TYPE_BULK && type != LIBUSB_TRANSFER_TYPE_INTERRUPT) continue;
        libusb_device_handle* h = nullptr;
        if (libusb_open(list[i], &h) != 0) break;
        libusb_set_auto_detach_kernel_driver(h, 1);
        if (libusb_claim_interface(h, a.bInterfaceNumber) != 0) {
          libusb_close(h);
          break;
        }
        *out = h;
        *iface = a.bInterfaceNumber;
        *endpoint = ep.bEndpointAddress;
        *packet = std::max<int>(8, ep.wMaxPacketSize);
        *interrupt = type == LIBUSB_TRANSFER_TYPE_INTERRUPT;
        *name = Hex4(d.idVendor) + ":" + Hex4(d.idProduct) + " on bus " +
                std::to_string(libusb_get_bus_number(list[i])) + " address " +
                std::to_string(libusb_get_device_address(list[i]));
        found = true;
        break;
      }
    }
    libusb_free_config_descriptor(config);
  }
  if (list) libusb_free_device_list(list, 1);
  return found;
}

}  // namespace

void UsbInputReader::Start() {
  impl_ = new Impl;
  if (int r = libusb_init(&impl_->ctx); r != 0)
    throw Error(selector_.ToString() + ": libusb_init: " + libusb_error_name(r));
  if (!OpenDevice(selector_, impl_->ctx, &impl_->handle, &impl_->interface, &impl_->endpoint,
                  &impl_->packet, &impl_->interrupt, &impl_->name))
    throw Error(selector_.ToString() +
                ": no such USB device is attached (or it cannot be opened: "
                "see docs/usb.md for the udev rule)");
  connected_ = true;
  on_status_("connected " + impl_->name, WallSeconds());
  thread_ = std::thread([this] { Run(); });
}

void UsbInputReader::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void UsbInputReader::Run() {
  std::vector<uint8_t> buf(static_cast<size_t>(impl_->packet));
  while (!stop_) {
    if (impl_->handle == nullptr) {  // unplugged: look for it again
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      if (OpenDevice(selector_, impl_->ctx, &impl_->handle, &impl_->interface, &impl_->endpoint,
                     &impl_->packet, &impl_->interrupt, &impl_->name)) {
        connected_ = true;
        on_status_("reconnected " + impl_->name, WallSeconds());
        buf.resize(static_cast<size_t>(impl_->packet));
      }
      continue;
    }
    int got = 0;
    const int r = impl_->interrupt
                      ? libusb_interrupt_transfer(impl_->handle, impl_->endpoint, buf.data(),
                                                  static_cast<int>(buf.size()), &got, 100)
                      : libusb_bulk_transfer(impl_->handle, impl_->endpoint, buf.data(),
                                             static_cast<int>(buf.size()), &got, 100);
    const double t = WallSeconds();
    if (got > 0) on_data_(buf.data(), got, t);
    if (r == 0 || r == LIBUSB_ERROR_TIMEOUT) continue;
    if (r == LIBUSB_ERROR_PIPE) {
      on_status_("endpoint stalled; halt cleared", t);
      libusb_clear_halt(impl_->handle, impl_->endpoint);
      continue;
    }
    if (r == LIBUSB_ERROR_NO_DEVICE || r == LIBUSB_ERROR_IO) {
      on_status_(std::string("unplugged (") + libusb_error_name(r) + "); waiting for it to return",
                 t);
      libusb_close(impl_->handle);
      impl_->handle = nullptr;
      connected_ = false;
      continue;
    }
    on_status_(std::string("transfer error ") + libusb_error_name(r), t);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

}  // namespace facemo::drivers
