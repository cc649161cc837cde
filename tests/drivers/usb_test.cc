// USB devices: the MTC and pedal decoders, and the real libusb reading devices that umockdev
// emulates in user space (no kernel USB exists here): a USB-MIDI timecode box sending MTC full
// frames and quarter frames over its bulk endpoint, a boot-keyboard footswitch on an interrupt
// endpoint; unplugging mid-transfer, a stalled endpoint and timeouts. The usbfs ioctls libusb
// sends are answered in-process (UMockdevIoctlBase); this binary runs under umockdev-wrapper.
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "capture/capture.h"
#include "core/error.h"
#include "core/take.h"
#include "drivers/usb.h"
#include "tests/support/testing.h"

namespace facemo::drivers {
namespace {

TEST(Mtc, FullFramesAndQuarterFramesDecode) {
  MtcDecoder d;
  // Full frame 10:20:30:12 at 25 fps (rate bits 01): F0 7F 7F 01 01 hh mm ss ff F7.
  const uint8_t full[] = {0xF0, 0x7F, 0x7F, 0x01, 0x01, (1 << 5) | 10, 20, 30, 12, 0xF7};
  for (uint8_t b : full) d.FeedMidiByte(b, 1.0);
  auto r = d.Take();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(r[0].full_frame);
  EXPECT_EQ(r[0].timecode.ToString(), "10:20:30:12");
  EXPECT_EQ(r[0].timecode.standard, TimecodeStandard::k25);
  // Quarter frames spelling 01:02:03:04 at 30 fps (rate 3): completes as 01:02:03:06.
  const int frames = 4, seconds = 3, minutes = 2, hours = 1, rate = 3;
  const uint8_t nibble[8] = {
      frames & 15,  frames >> 4,  seconds & 15, seconds >> 4,
      minutes & 15, minutes >> 4, hours & 15,   static_cast<uint8_t>((hours >> 4) | (rate << 1))};
  for (int piece = 0; piece < 8; ++piece) {
    // As USB-MIDI event packets: CIN 2 (two-byte system common), cable 0.
    const uint8_t p[4] = {0x02, 0xF1, static_cast<uint8_t>((piece << 4) | nibble[piece]), 0};
    d.FeedUsbMidiPacket(p, 2.0 + piece * 0.01);
  }
  r = d.Take();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_FALSE(r[0].full_frame);
  EXPECT_EQ(r[0].timecode.ToString(), "01:02:03:06");
  EXPECT_DOUBLE_EQ(r[0].host_time_s, 2.07);
  // Out of order pieces give nothing; a broken SysEx neither.
  for (int piece : {0, 1, 2, 4, 5, 6, 7}) d.FeedMidiByte(0xF1, 3), d.FeedMidiByte(piece << 4, 3);
  const uint8_t broken[] = {0xF0, 0x7F, 0x7F, 0x01, 0xF1};
  for (uint8_t b : broken) d.FeedMidiByte(b, 3);
  EXPECT_TRUE(d.Take().empty());
}

TEST(Pedal, PressesAreNewKeys) {
  PedalDecoder p;
  const uint8_t up[8] = {}, down[8] = {0, 0, 0x05, 0, 0, 0, 0, 0};
  EXPECT_EQ(p.Feed(down, 8), (std::vector<uint8_t>{0x05}));
  EXPECT_TRUE(p.Feed(down, 8).empty());  // held
  EXPECT_TRUE(p.Feed(up, 8).empty());
  EXPECT_EQ(p.Feed(down, 8).size(), 1u);
}

// One emulated device: a queue of what its IN endpoint returns, answered through usbfs ioctls.
struct Emulated {
  struct Reply {
    std::vector<uint8_t> data;
    int status = 0;  // 0, or -EPIPE for a stall
  };
  std::mutex mu;
  std::deque<Reply> replies;
  std::vector<UMockdevIoctlData*> flying, discarded;
  bool unplugged = false;
  int submits = 0;
};

gboolean HandleIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, Emulated* dev) {
  const long request = umockdev_ioctl_client_get_request(client);
  UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
  std::lock_guard<std::mutex> lock(dev->mu);
  if (dev->unplugged && request != USBDEVFS_REAPURBNDELAY && request != USBDEVFS_REAPURB &&
      request != USBDEVFS_DISCARDURB) {
    umockdev_ioctl_client_complete(client, -1, ENODEV);
    return TRUE;
  }
  switch (request) {
    case USBDEVFS_GET_CAPABILITIES: {
      UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
      *reinterpret_cast<guint32*>(d->data) =
          USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
          USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
      umockdev_ioctl_data_unref(d);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_CLAIMINTERFACE:
    case USBDEVFS_RELEASEINTERFACE:
    case USBDEVFS_CLEAR_HALT:
    case USBDEVFS_RESET:
    case USBDEVFS_RESETEP:
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    case USBDEVFS_GETDRIVER:
    case USBDEVFS_IOCTL:  // no kernel driver bound: nothing to detach
      umockdev_ioctl_client_complete(client, -1, ENODATA);
      return TRUE;
    case USBDEVFS_SUBMITURB: {
      UMockdevIoctlData* urb = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
      auto* u = reinterpret_cast<usbdevfs_urb*>(urb->data);
      UMockdevIoctlData* buffer =
          umockdev_ioctl_data_resolve(urb, G_STRUCT_OFFSET(usbdevfs_urb, buffer),
                                      static_cast<gsize>(u->buffer_length), nullptr);
      umockdev_ioctl_data_unref(buffer);
      dev->flying.push_back(urb);
      ++dev->submits;
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_REAPURB:
    case USBDEVFS_REAPURBNDELAY: {
      UMockdevIoctlData* urb = nullptr;
      if (!dev->discarded.empty()) {
        urb = dev->discarded.front();
        dev->discarded.erase(dev->discarded.begin());
        reinterpret_cast<usbdevfs_urb*>(urb->data)->status = -ENOENT;
      } else if (!dev->flying.empty() && dev->unplugged) {
        urb = dev->flying.front();
        dev->flying.erase(dev->flying.begin());
        reinterpret_cast<usbdevfs_urb*>(urb->data)->status = -ENODEV;
      } else if (!dev->flying.empty() && !dev->replies.empty()) {
        urb = dev->flying.front();
        dev->flying.erase(dev->flying.begin());
        auto* u = reinterpret_cast<usbdevfs_urb*>(urb->data);
        const Emulated::Reply r = dev->replies.front();
        dev->replies.pop_front();
        const int n = std::min<int>(static_cast<int>(r.data.size()), u->buffer_length);
        if (n > 0) std::memcpy(u->buffer, r.data.data(), static_cast<size_t>(n));
        u->actual_length = r.status ? 0 : n;
        u->status = r.status;
      }
      if (urb == nullptr) {
        umockdev_ioctl_client_complete(client, -1, EAGAIN);
        return TRUE;
      }
      UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
      umockdev_ioctl_data_set_ptr(ptr, 0, urb);
      umockdev_ioctl_data_unref(ptr);
      umockdev_ioctl_data_unref(urb);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_DISCARDURB: {
      const auto addr = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
      for (auto it = dev->flying.begin(); it != dev->flying.end(); ++it) {
        if ((*it)->client_addr == addr) {
          dev->discarded.push_back(*it);
          dev->flying.erase(it);
          umockdev_ioctl_client_complete(client, 0, 0);
          return TRUE;
        }
      }
      umockdev_ioctl_client_complete(client, -1, EINVAL);
      return TRUE;
    }
    default:
      return FALSE;
  }
}

// Descriptors: a class-compliant USB-MIDI interface (audio class, MIDI streaming subclass, bulk
// IN 0x81 / OUT 0x01) and a boot keyboard (HID, boot subclass, keyboard protocol, interrupt IN).
const char* kMidiDescriptors =
    "12010002000000401a86917601000102030109022000010100803209040000020103000007058102400000"
    "0705010240000a";
const char* kPedalDescriptors =
    "1201000200000008450c03740100010203010902220001010080320904000001030101000921110100012241"
    "000705810308000a";

class UsbDevice : public ::testing::Test {
 protected:
  void Attach(const char* descriptors, const char* vid, const char* pid) {
    const char* preload = std::getenv("LD_PRELOAD");
    if (preload == nullptr || std::strstr(preload, "umockdev-preload") == nullptr)
      GTEST_SKIP() << "not running under umockdev-wrapper (ctest runs it so)";
    testbed_ = umockdev_testbed_new();
    handler_ = umockdev_ioctl_base_new();
    g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(HandleIoctl), &dev_);
    ASSERT_TRUE(umockdev_testbed_attach_ioctl(testbed_, "/dev/bus/usb/001/002", handler_, nullptr));
    const std::string spec = std::string("P: /devices/usb1/1-1\nN: bus/usb/001/002\n") +
                             "E: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: BUSNUM=001\n" +
                             "E: DEVNUM=002\nE: DEVNAME=/dev/bus/usb/001/002\n" +
                             "A: busnum=1\\n\nA: devnum=2\\n\nA: bConfigurationValue=1\\n\n" +
                             "A: speed=12\\n\nA: idVendor=" + vid + "\\n\nA: idProduct=" + pid +
                             "\\n\nH: descriptors=" + descriptors + "\n";
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, spec.c_str(), nullptr));
  }
  void TearDown() override {
    if (handler_) g_object_unref(handler_);
    if (testbed_) g_object_unref(testbed_);
  }
  void Queue(std::vector<uint8_t> data, int status = 0) {
    std::lock_guard<std::mutex> lock(dev_.mu);
    dev_.replies.push_back({std::move(data), status});
  }
  static bool WaitFor(const std::function<bool()>& done, double seconds = 5) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return done();
  }
  UMockdevTestbed* testbed_ = nullptr;
  UMockdevIoctlBase* handler_ = nullptr;
  Emulated dev_;
};

TEST_F(UsbDevice, MidiTimecodeBoxThroughLibusbSurvivesStallTimeoutAndUnplug) {
  Attach(kMidiDescriptors, "861a", "7691");
  if (IsSkipped()) return;
  std::mutex mu;
  MtcDecoder mtc;
  std::vector<MtcDecoder::Reading> readings;
  std::vector<std::string> status;
  UsbInputReader reader(
      UsbSelector::Parse("usb-midi:861a:7691"),
      [&](const uint8_t* d, int n, double t) {
        std::lock_guard<std::mutex> l(mu);
        for (int i = 0; i + 3 < n; i += 4) mtc.FeedUsbMidiPacket(d + i, t);
        for (auto& r : mtc.Take()) readings.push_back(r);
      },
      [&](const std::string& line, double) {
        std::lock_guard<std::mutex> l(mu);
        status.push_back(line);
      });
  reader.Start();
  // A full frame (four USB-MIDI packets in one transfer: CIN 4, 4, 7 for SysEx), then a timeout
  // (nothing queued for a while), a stall, and quarter frames.
  Queue({0x04, 0xF0, 0x7F, 0x7F, 0x04, 0x01, 0x01, (3 << 5) | 10, 0x07, 0, 0, 5, 0x05, 0xF7, 0, 0});
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> l(mu);
    return readings.size() == 1;
  }));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // several 100 ms timeouts
  Queue({}, -EPIPE);
  std::vector<uint8_t> quarters;
  const uint8_t nib[8] = {5, 0, 0, 0, 0, 0, 10, 3 << 1};  // 10:00:00:05 at 30 fps
  for (int piece = 0; piece < 8; ++piece)
    quarters.insert(quarters.end(), {0x02, 0xF1, static_cast<uint8_t>(piece << 4 | nib[piece]), 0});
  Queue(quarters);
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> l(mu);
    return readings.size() == 2;
  }));
  {
    std::lock_guard<std::mutex> l(mu);
    EXPECT_EQ(readings[0].timecode.ToString(), "10:00:00:05");
    EXPECT_TRUE(readings[0].full_frame);
    EXPECT_EQ(readings[1].timecode.ToString(), "10:00:00:07");  // + the two frames of sending
    bool stalled = false;
    for (const auto& s : status) stalled = stalled || s.find("stalled") != std::string::npos;
    EXPECT_TRUE(stalled);
  }
  // Unplug mid-transfer: reported; back again: reopened, readings continue.
  {
    std::lock_guard<std::mutex> l(dev_.mu);
    dev_.unplugged = true;
  }
  ASSERT_TRUE(WaitFor([&] { return !reader.connected(); }));
  {
    std::lock_guard<std::mutex> l(dev_.mu);
    dev_.unplugged = false;
  }
  ASSERT_TRUE(WaitFor([&] { return reader.connected(); }));
  Queue({0x04, 0xF0, 0x7F, 0x7F, 0x04, 0x01, 0x01, (3 << 5) | 10, 0x07, 0, 1, 0, 0x05, 0xF7, 0, 0});
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> l(mu);
    return readings.size() == 3;
  }));
  reader.Stop();
  std::lock_guard<std::mutex> l(mu);
  EXPECT_EQ(readings[2].timecode.ToString(), "10:00:01:00");
  std::string all;
  for (const auto& s : status) all += s + "\n";
  EXPECT_NE(all.find("unplugged"), std::string::npos) << all;
  EXPECT_NE(all.find("reconnected"), std::string::npos) << all;
}

TEST_F(UsbDevice, FootswitchPressesBecomeMarks) {
  Attach(kPedalDescriptors, "0c45", "7403");
  if (IsSkipped()) return;
  std::mutex mu;
  PedalDecoder pedal;
  int presses = 0;
  UsbInputReader reader(
      UsbSelector::Parse("usb-hid:0c45:7403"),
      [&](const uint8_t* d, int n, double) {
        std::lock_guard<std::mutex> l(mu);
        presses += static_cast<int>(pedal.Feed(d, n).size());
      },
      [](const std::string&, double) {});
  reader.Start();
  for (int i = 0; i < 3; ++i) {
    Queue({0, 0, 0x05, 0, 0, 0, 0, 0});
    Queue({0, 0, 0, 0, 0, 0, 0, 0});
  }
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> l(mu);
    return presses == 3;
  }));
  reader.Stop();
  EXPECT_THROW(UsbInputReader(UsbSelector::Parse("usb-hid:1234:5678"), nullptr,
                              [](const std::string&, double) {})
                   .Start(),
               Error);
  EXPECT_THROW(UsbSelector::Parse("usb-hid:xyz"), Error);
}

// facemo-capture with a USB timecode reader and a footswitch beside a replayed take: the child
// process inherits the umockdev environment, its usbfs ioctls come back to this process.
TEST_F(UsbDevice, CaptureRecordsUsbTimecodeAndPedalMarksAndAnUnplug) {
  Attach(kMidiDescriptors, "861a", "7691");
  if (IsSkipped()) return;
  // A second device: the footswitch at address 3, with its own emulation.
  Emulated pedal;
  UMockdevIoctlBase* pedal_handler = umockdev_ioctl_base_new();
  g_signal_connect(pedal_handler, "handle-ioctl", G_CALLBACK(HandleIoctl), &pedal);
  ASSERT_TRUE(
      umockdev_testbed_attach_ioctl(testbed_, "/dev/bus/usb/001/003", pedal_handler, nullptr));
  const std::string spec = std::string("P: /devices/usb1/1-2\nN: bus/usb/001/003\n") +
                           "E: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: BUSNUM=001\n" +
                           "E: DEVNUM=003\nE: DEVNAME=/dev/bus/usb/001/003\n" +
                           "A: busnum=1\\n\nA: devnum=3\\n\nA: bConfigurationValue=1\\n\n" +
                           "A: speed=12\\n\nH: descriptors=" + kPedalDescriptors + "\n";
  ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, spec.c_str(), nullptr));
  facemo::testing::ScratchDir dir;
  const std::string take = std::string(FACEMO_SOURCE_DIR) + "/fixtures/session/s026_happy";
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string session = (dir / "s").string(),
                      bin = std::string(FACEMO_BIN_DIR) + "/facemo-capture";
    const std::string src = "replay:" + take;
    execl(bin.c_str(), "facemo-capture", "--source", src.c_str(), "--session", session.c_str(),
          "--take", "t", "--timecode", "usb-midi:861a:7691", "--pedal", "usb-hid:0c45:7403", "-q",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // While the take plays (about 3 s at its pace): a full frame, a press, an unplug and return.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Queue(
      {0x04, 0xF0, 0x7F, 0x7F, 0x04, 0x01, 0x01, (1 << 5) | 9, 0x07, 59, 58, 20, 0x05, 0xF7, 0, 0});
  {
    std::lock_guard<std::mutex> l(pedal.mu);
    pedal.replies.push_back({{0, 0, 0x05, 0, 0, 0, 0, 0}, 0});
    pedal.replies.push_back({{0, 0, 0, 0, 0, 0, 0, 0}, 0});
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  {
    std::lock_guard<std::mutex> l(dev_.mu);
    dev_.unplugged = true;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  {
    std::lock_guard<std::mutex> l(dev_.mu);
    dev_.unplugged = false;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  g_object_unref(pedal_handler);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  const Take got = ReadTakeFolder(dir / "s/t");
  const auto& cap = got.manifest.extra["capture"];
  ASSERT_TRUE(cap.contains("usb_timecode")) << cap.dump();
  EXPECT_EQ(cap["usb_timecode"][0]["timecode"], "09:59:58:20");
  int marks = 0;
  for (const auto& e : got.manifest.events)
    marks += e.kind == EventKind::kMark && e.label.rfind("pedal", 0) == 0;
  EXPECT_EQ(marks, 1);
  const std::string notes = cap["device_notes"].dump();
  EXPECT_NE(notes.find("unplugged"), std::string::npos) << notes;
  EXPECT_NE(notes.find("reconnected"), std::string::npos) << notes;
  EXPECT_EQ(got.manifest.dropped_frames.size(), 0u);  // the marker stream went on meanwhile
}

}  // namespace
}  // namespace facemo::drivers
