// The in-memory entry points of the readers (what the fuzz targets and a network buffer use) read
// exactly what the file readers read, errors included, on files written by real systems.
#include <gtest/gtest.h>

#include "core/c3d.h"
#include "core/error.h"
#include "core/labels.h"
#include "core/memory_input.h"
#include "core/textgrid.h"
#include "core/trc.h"
#include "core/wav.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

std::vector<uint8_t> Bytes(const std::filesystem::path& path) {
  const std::string s = facemo::testing::ReadFileBytes(path);
  return {s.begin(), s.end()};
}

TEST(MemoryReaders, ReadWhatTheFileReadersRead) {
  FACEMO_REQUIRE_SHARED(dir, "c3d");
  for (const char* name :
       {"Eb015pi.c3d", "Eb015vr.c3d", "Eb015sr.c3d", "vicon-markers_analogs.c3d"}) {
    const auto from_file = ReadC3d(dir / name);
    const auto from_memory = ReadC3dBytes(Bytes(dir / name), name);
    EXPECT_EQ(from_memory.points.labels, from_file.points.labels) << name;
    EXPECT_EQ(from_memory.points.positions_mm, from_file.points.positions_mm) << name;
    EXPECT_EQ(from_memory.points.flags, from_file.points.flags) << name;
    EXPECT_EQ(from_memory.analog_raw, from_file.analog_raw) << name;
  }
  const auto trc = facemo::testing::SharedData("trc/Gait.trc");
  EXPECT_EQ(ReadTrcBytes(Bytes(trc), "Gait.trc").positions_mm, ReadTrc(trc).positions_mm);
  const auto wav = facemo::testing::SharedData("av/test1.wav");
  const Audio a = ReadAudioBytes(Bytes(wav), "test1.wav"), b = ReadAudio(wav);
  EXPECT_EQ(a.sample_rate_hz, b.sample_rate_hz);
  EXPECT_EQ(a.channels, b.channels);
  EXPECT_EQ(a.samples, b.samples);
  const auto labels = facemo::testing::SharedData("ema/haskins-f01/F01_B01_S01_R01_N.phones.lab");
  const auto bytes = Bytes(labels);
  MemoryInput in(bytes);
  const auto l1 = ReadLabelFile(in, "x.lab"), l2 = ReadLabelFile(labels);
  ASSERT_EQ(l1.size(), l2.size());
  for (size_t i = 0; i < l1.size(); ++i) EXPECT_EQ(l1[i].label, l2[i].label);
}

TEST(MemoryReaders, TruncatedBytesFailAsTheFileWould) {
  FACEMO_REQUIRE_SHARED(path, "c3d/Eb015pi.c3d");
  auto bytes = Bytes(path);
  bytes.resize(bytes.size() / 2);
  try {
    ReadC3dBytes(bytes, "half.c3d");
    FAIL() << "a truncated C3D was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("half.c3d"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  const std::vector<uint8_t> junk = {'R', 'I', 'F', 'F', 1, 2, 3};
  EXPECT_THROW(ReadAudioBytes(junk, "junk.wav"), Error);
  EXPECT_THROW(ReadTextGridBytes(junk, "junk.TextGrid"), Error);
}

}  // namespace
}  // namespace facemo
