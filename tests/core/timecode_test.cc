#include "core/timecode.h"

#include "core/error.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

TEST(Timecode, FrameNumbersRoundTripForEveryStandard) {
  for (TimecodeStandard s :
       {TimecodeStandard::k24, TimecodeStandard::k25, TimecodeStandard::k2997Drop,
        TimecodeStandard::k2997NonDrop, TimecodeStandard::k30}) {
    for (int64_t n = 0; n < 24LL * 3600 * 30; n += 997) {
      const Timecode tc = Timecode::FromFrameNumber(n, s);
      if (s != TimecodeStandard::k2997Drop && n >= 24LL * 3600 * NominalFramesPerSecond(s))
        continue;
      if (s == TimecodeStandard::k2997Drop && n >= 24LL * 6 * 17982) continue;
      ASSERT_EQ(tc.ToFrameNumber(), n) << TimecodeStandardName(s) << " " << tc.ToString();
      ASSERT_EQ(Timecode::Parse(tc.ToString(), s), tc);
    }
  }
}

// Drop-frame: labels ;00 and ;01 are skipped at each minute except every tenth.
TEST(Timecode, DropFrameSkipsLabels) {
  const TimecodeStandard df = TimecodeStandard::k2997Drop;
  EXPECT_EQ(Timecode::FromFrameNumber(1799, df).ToString(), "00:00:59;29");
  EXPECT_EQ(Timecode::FromFrameNumber(1800, df).ToString(), "00:01:00;02");
  EXPECT_EQ(Timecode::FromFrameNumber(17982, df).ToString(), "00:10:00;00");
  EXPECT_THROW(Timecode::Parse("00:01:00;00", df), Error);
  EXPECT_NO_THROW(Timecode::Parse("00:10:00;00", df));
  // One hour of drop-frame timecode is 107892 frames: 3600 s * 30000/1001 within a frame.
  EXPECT_EQ(Timecode::Parse("01:00:00;00", df).ToFrameNumber(), 107892);
  EXPECT_NEAR(Timecode::Parse("01:00:00;00", df).ToSeconds(), 3600.0, 0.004);
}

TEST(Timecode, SubframesAndBadText) {
  const Timecode tc = Timecode::Parse("10:20:30:12.3", TimecodeStandard::k30, 4);
  EXPECT_EQ(tc.subframe, 3);
  EXPECT_EQ(tc.ToString(), "10:20:30:12.3");
  EXPECT_NEAR(tc.ToSeconds(), 10 * 3600 + 20 * 60 + 30 + (12 + 0.75) / 30.0, 1e-9);
  EXPECT_THROW(Timecode::Parse("10:20:30:12.4", TimecodeStandard::k30, 4), Error);
  EXPECT_THROW(Timecode::Parse("25:00:00:00", TimecodeStandard::k25), Error);
  EXPECT_THROW(Timecode::Parse("00:00:00:25", TimecodeStandard::k25), Error);
  EXPECT_THROW(Timecode::Parse("garbage", TimecodeStandard::k25), Error);
}

}  // namespace
}  // namespace facemo
