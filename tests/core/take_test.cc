#include "core/take.h"

#include <fstream>

#include "core/error.h"
#include "core/json_io.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

Take MakeTake() {
  Take t;
  t.manifest.take_id = "s001_happy";
  t.manifest.subject = "performer";
  t.manifest.sentence = "The birch canoe slid on the smooth planks.";
  t.manifest.expression = "happy";
  t.manifest.created_utc = "2026-12-13T10:00:00Z";
  t.manifest.rig = "facemo-rig (simulated)";
  t.manifest.devices = {{"marker-stream", "mks1", "sim-1", "127.0.0.1:7400"}};
  Timecode tc = Timecode::Parse("10:00:00;02", TimecodeStandard::k2997Drop, 4);
  t.manifest.timecode = tc;
  t.manifest.dropped_frames = {17, 18};
  t.manifest.events = {{EventKind::kTakeStart, 0.0, "", "", "", ""},
                       {EventKind::kMark, 0.5, "pedal", "General", "", "footswitch"}};
  t.markers.labels = {"UL", "LL", "LC", "RC"};
  t.markers.rate_hz = 120.0;
  t.manifest.frame_rate_hz = 120.0;
  t.markers.first_frame = 1;
  t.markers.Resize(240);
  for (int64_t f = 0; f < 240; ++f) {
    for (int m = 0; m < 4; ++m) {
      if (f >= 17 && f <= 18) continue;  // dropped frames stay occluded
      t.markers.set_position(f, m, Eigen::Vector3f(10.0f * m, 0.1f * f, 800.0f));
      const size_t s = t.markers.sample_index(f, m);
      t.markers.flags[s] = (f == 30 && m == 1) ? (kSampleOccluded | kSampleInterpolated) : 0;
      t.markers.residuals_mm[s] = 0.2f;
    }
  }
  t.analog.labels = {"pedal", "sync"};
  t.analog.units = {"V", "V"};
  t.analog.rate_hz = 480.0;
  t.analog.sample_count = 240 * 4;
  for (int64_t i = 0; i < t.analog.sample_count * 2; ++i)
    t.analog.values.push_back(0.001f * static_cast<float>(i % 977));
  Audio a;
  a.sample_rate_hz = 48000;
  a.encoding = SampleEncoding::kPcm24;
  a.samples.assign(96000, 0.0f);
  for (size_t i = 0; i < a.samples.size(); ++i)
    a.samples[i] = static_cast<float>((static_cast<int>(i % 200) - 100) / 8388608.0);
  a.bext = BroadcastInfo{};
  a.bext->time_reference = 10ull * 3600 * 48000;
  t.audio = a;
  return t;
}

TEST(Take, FolderRoundTrip) {
  ScratchDir scratch;
  Take t = MakeTake();
  WriteTakeFolder(scratch / "s001_happy", t);
  const Take back = ReadTakeFolder(scratch / "s001_happy");
  EXPECT_EQ(back.manifest.take_id, "s001_happy");
  EXPECT_EQ(back.manifest.sentence, t.manifest.sentence);
  EXPECT_EQ(back.manifest.expression, "happy");
  ASSERT_TRUE(back.manifest.timecode.has_value());
  EXPECT_EQ(*back.manifest.timecode, *t.manifest.timecode);
  EXPECT_EQ(back.manifest.dropped_frames, t.manifest.dropped_frames);
  ASSERT_EQ(back.manifest.events.size(), 2u);
  EXPECT_EQ(back.manifest.events[1].label, "pedal");
  EXPECT_EQ(back.manifest.devices, t.manifest.devices);
  EXPECT_EQ(back.manifest.frame_count, 240);
  EXPECT_EQ(back.markers.labels, t.markers.labels);
  EXPECT_EQ(back.markers.positions_mm, t.markers.positions_mm);
  EXPECT_EQ(back.markers.flags, t.markers.flags);  // provenance survives the file
  EXPECT_EQ(back.analog.labels, t.analog.labels);
  EXPECT_EQ(back.analog.units, t.analog.units);
  EXPECT_DOUBLE_EQ(back.analog.rate_hz, 480.0);
  EXPECT_EQ(back.analog.values, t.analog.values);
  ASSERT_TRUE(back.audio.has_value());
  EXPECT_EQ(back.audio->samples, t.audio->samples);
  EXPECT_EQ(back.audio->bext->time_reference, t.audio->bext->time_reference);
  EXPECT_EQ(back.manifest.files.at("markers").sha256.size(), 64u);
  EXPECT_EQ(ListTakeFolders(scratch.path()).size(), 1u);
  // No temporaries left behind.
  for (const auto& e : std::filesystem::directory_iterator(scratch / "s001_happy")) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST(Take, ChecksumMismatchIsCaught) {
  ScratchDir scratch;
  Take t = MakeTake();
  WriteTakeFolder(scratch / "t", t);
  {
    std::fstream f(scratch / "t" / "take.wav", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-10, std::ios::end);
    f.put('\x55');
  }
  try {
    ReadTakeFolder(scratch / "t");
    FAIL() << "a damaged file must be reported";
  } catch (const Error& e) {
    const std::string chain = FormatErrorChain(e);
    EXPECT_NE(chain.find("take.wav"), std::string::npos) << chain;
    EXPECT_NE(chain.find("sha256"), std::string::npos) << chain;
  }
}

// take.json's clean record says how many samples facemo-clean computed; flags that disagree
// (the markers changed after clean wrote them) are not believed: every sample reads as measured,
// with a warning naming the file. A record that agrees changes nothing.
TEST(Take, ProvenanceFlagsAreCheckedAgainstTheCleanRecord) {
  ScratchDir scratch;
  Take t = MakeTake();  // one interpolated sample
  t.manifest.extra["clean"] = {{"gaps", {{{"marker", "LL"}, {"frames", 1}}}}};
  WriteTakeFolder(scratch / "agrees", t);
  ::testing::internal::CaptureStderr();
  const Take agrees = ReadTakeFolder(scratch / "agrees");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(agrees.markers.flags[agrees.markers.sample_index(30, 1)],
            kSampleOccluded | kSampleInterpolated);
  t.manifest.extra["clean"]["gaps"][0]["frames"] = 12;
  WriteTakeFolder(scratch / "disagrees", t);
  ::testing::internal::CaptureStderr();
  const Take disagrees = ReadTakeFolder(scratch / "disagrees");
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("take.c3d: its provenance flags mark 1 samples computed where take.json's "
                     "clean record filled 12"),
            std::string::npos)
      << err;
  EXPECT_EQ(disagrees.markers.flags[disagrees.markers.sample_index(30, 1)], 0);
}

TEST(Manifest, UnknownFieldsKeptAndVersionsChecked) {
  ScratchDir scratch;
  nlohmann::json j = ManifestToJson(MakeTake().manifest);
  j["future_field"] = {{"a", 1}};
  const TakeManifest m = ManifestFromJson(j, "take.json");
  EXPECT_EQ(ManifestToJson(m)["future_field"]["a"], 1);
  j["version"] = 99;
  try {
    ManifestFromJson(j, "x/take.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("x/take.json: version: expected"), std::string::npos)
        << e.what();
  }
  j["version"] = 1;
  j["frame_rate_hz"] = "fast";
  try {
    ManifestFromJson(j, "x/take.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame_rate_hz: expected a number"), std::string::npos)
        << e.what();
  }
  j["frame_rate_hz"] = 120;
  j["files"]["markers"]["path"] = "../../etc/passwd";
  EXPECT_THROW(ManifestFromJson(j, "x/take.json"), Error);
  std::ofstream(scratch / "broken.json") << "{\"format\": \"facemo-take\", ";
  EXPECT_THROW(ReadJsonFile(scratch / "broken.json"), Error);
}

}  // namespace
}  // namespace facemo
