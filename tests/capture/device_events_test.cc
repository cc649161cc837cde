// capture/device_events: every device event survives the journal label it is written as, and a
// journalled EVENT that is not a device's stays the rig's own.
#include "capture/device_events.h"

#include <gtest/gtest.h>

namespace facemo::capture {
namespace {

TEST(DeviceEvents, EachKindRoundTripsThroughItsJournalLabel) {
  const Timecode tc = Timecode::Parse("10:00:01:12", TimecodeStandard::k25);
  const JournalLabel reading = EncodeDeviceEvent(UsbTimecodeReading{tc});
  EXPECT_EQ(reading.kind, 3);
  EXPECT_EQ(reading.label, "usb timecode 10:00:01:12 25");
  const auto back = DecodeDeviceEvent(reading.kind, reading.label);
  ASSERT_TRUE(back && std::holds_alternative<UsbTimecodeReading>(*back));
  EXPECT_EQ(std::get<UsbTimecodeReading>(*back).timecode.ToString(), "10:00:01:12");
  EXPECT_EQ(std::get<UsbTimecodeReading>(*back).timecode.standard, TimecodeStandard::k25);

  const JournalLabel status = EncodeDeviceEvent(DeviceStatus{"usb-midi:1234:5678", "unplugged"});
  EXPECT_EQ(status.label, "usb usb-midi:1234:5678: unplugged");
  const auto s = DecodeDeviceEvent(status.kind, status.label);
  ASSERT_TRUE(s && std::holds_alternative<DeviceStatus>(*s));
  EXPECT_EQ(std::get<DeviceStatus>(*s).device, "usb-midi:1234:5678");
  EXPECT_EQ(std::get<DeviceStatus>(*s).text, "unplugged");

  // A pedal press is a mark: the manifest keeps it as an event, not as a device record.
  const JournalLabel pedal = EncodeDeviceEvent(PedalPress{30});
  EXPECT_EQ(pedal.kind, 2);
  EXPECT_EQ(pedal.label, "pedal (key 30)");
  EXPECT_FALSE(DecodeDeviceEvent(pedal.kind, pedal.label));
}

TEST(DeviceEvents, TheRigsEventsAndDamagedReadingsAreNotLost) {
  // The rig's own events, whatever their label, are not the devices'.
  EXPECT_FALSE(DecodeDeviceEvent(3, "slate 4"));
  EXPECT_FALSE(DecodeDeviceEvent(2, "usb timecode 10:00:00:00 25"));
  // A reading that does not parse stays a status line (a note of the take), not dropped.
  for (const char* damaged :
       {"usb timecode 10:00", "usb timecode 10:00:00:00 17", "usb timecode 99:99:99:99 25"}) {
    const auto d = DecodeDeviceEvent(3, damaged);
    ASSERT_TRUE(d && std::holds_alternative<DeviceStatus>(*d)) << damaged;
  }
}

}  // namespace
}  // namespace facemo::capture
