#include "core/trc.h"

#include <fstream>

#include "core/c3d.h"
#include "core/error.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

TEST(TrcReal, EveryCompleteFileReads) {
  FACEMO_REQUIRE_SHARED(gait, "trc/Gait.trc");
  FACEMO_REQUIRE_SHARED(knee, "trc/Knee.trc");
  FACEMO_REQUIRE_SHARED(res, "trc/Res16bits.trc");
  const MarkerTrajectories g = ReadTrc(gait);
  EXPECT_EQ(g.marker_count(), 66);
  EXPECT_EQ(g.frame_count, 487);
  EXPECT_DOUBLE_EQ(g.rate_hz, 100.0);
  EXPECT_EQ(g.labels[0], "R.Shoulder");
  const MarkerTrajectories k = ReadTrc(knee);
  EXPECT_EQ(k.marker_count(), 71);
  EXPECT_EQ(k.frame_count, 200);
  EXPECT_NEAR(k.position(0, 0).x(), 256.84422, 1e-4);
  EXPECT_NEAR(k.position(0, 0).z(), 121.77992, 1e-4);
  const MarkerTrajectories r = ReadTrc(res);
  EXPECT_EQ(r.marker_count(), 44);
  EXPECT_NEAR(r.position(0, 0).y(), -284.70554, 1e-4);
}

// The same capture exported by BTK as C3D and as TRC: both readers must agree.
TEST(TrcReal, AgreesWithTheC3dOfTheSameTrial) {
  FACEMO_REQUIRE_SHARED(trc, "trc/Res16bits.trc");
  FACEMO_REQUIRE_SHARED(c3d, "c3d/Res16bits.c3d");
  const MarkerTrajectories t = ReadTrc(trc);
  const C3dFile c = ReadC3d(c3d);
  ASSERT_EQ(t.marker_count(), c.points.marker_count());
  ASSERT_EQ(t.frame_count, c.points.frame_count);
  float worst = 0.0f;
  int compared = 0;
  for (size_t s = 0; s < t.flags.size(); ++s) {
    if (!SampleHasPosition(t.flags[s]) || !SampleHasPosition(c.points.flags[s])) continue;
    for (int k = 0; k < 3; ++k)
      worst =
          std::max(worst, std::fabs(t.positions_mm[3 * s + k] - c.points.positions_mm[3 * s + k]));
    ++compared;
  }
  EXPECT_GT(compared, 4000);
  EXPECT_LT(worst, 1e-3f);  // the TRC prints 5 decimals
}

TEST(TrcReal, TruncatedFailsClearly) {
  FACEMO_REQUIRE_SHARED(path, "trc/Truncated.trc");
  try {
    ReadTrc(path);
    FAIL() << "Truncated.trc must not read";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("Truncated.trc"), std::string::npos) << msg;
    EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
  }
}

TEST(Trc, RoundTripKeepsValuesAndGaps) {
  ScratchDir scratch;
  MarkerTrajectories m;
  m.labels = {"UL", "LL", "nose tip"};
  m.rate_hz = 120.0;
  m.first_frame = 10;
  m.Resize(50);
  for (int64_t f = 0; f < 50; ++f) {
    for (int k = 0; k < 3; ++k) {
      if ((f + k) % 11 == 0) continue;  // a gap
      m.set_position(f, k, Eigen::Vector3f(1.5f * f, -2.25f * k, 1000.125f + f));
      m.flags[m.sample_index(f, k)] = 0;
    }
  }
  WriteTrc(scratch / "m.trc", m);
  const MarkerTrajectories back = ReadTrc(scratch / "m.trc");
  EXPECT_EQ(back.labels, m.labels);
  EXPECT_EQ(back.first_frame, 10);
  EXPECT_DOUBLE_EQ(back.rate_hz, 120.0);
  ASSERT_EQ(back.frame_count, 50);
  for (size_t s = 0; s < m.flags.size(); ++s) {
    EXPECT_EQ(SampleHasPosition(back.flags[s]), SampleHasPosition(m.flags[s])) << s;
    if (SampleHasPosition(m.flags[s])) {
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(back.positions_mm[3 * s + c], m.positions_mm[3 * s + c], 1e-4);
    }
  }
}

TEST(Trc, BadFieldsNameLineAndColumn) {
  ScratchDir scratch;
  std::ofstream(scratch / "bad.trc") << "PathFileType\t4\t(X/Y/Z)\tbad.trc\n"
                                        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
                                        "100\t100\t2\t1\tmm\n"
                                        "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n"
                                        "1\t0.00\t1\t2\t3\n2\t0.01\t1\tnope\t3\n";
  try {
    ReadTrc(scratch / "bad.trc");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line 8: column 4 (A)"), std::string::npos) << e.what();
  }
  std::ofstream(scratch / "huge.trc") << "PathFileType\t4\t(X/Y/Z)\thuge.trc\n"
                                         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
                                         "100\t100\t999999999999\t1\tmm\n";
  EXPECT_THROW(ReadTrc(scratch / "huge.trc"), Error);  // refused before allocating
}

}  // namespace
}  // namespace facemo
