#include "core/wav.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/media.h"
#include "core/subprocess.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

Audio Tone(int rate, int channels, SampleEncoding enc, int frames) {
  Audio a;
  a.sample_rate_hz = rate;
  a.channels = channels;
  a.encoding = enc;
  const double quantum = enc == SampleEncoding::kPcm16   ? 32768.0
                         : enc == SampleEncoding::kPcm24 ? 8388608.0
                                                         : 0.0;
  for (int i = 0; i < frames; ++i) {
    for (int c = 0; c < channels; ++c) {
      double v = 0.8 * std::sin(2 * M_PI * 440.0 * (c + 1) * i / rate);
      if (quantum > 0) v = std::round(v * quantum) / quantum;  // representable exactly
      a.samples.push_back(static_cast<float>(v));
    }
  }
  return a;
}

class WavRoundTrip : public ::testing::TestWithParam<SampleEncoding> {};

TEST_P(WavRoundTrip, SamplesAreBitExact) {
  ScratchDir scratch;
  for (int rate : {16000, 44100, 48000, 96000}) {
    for (int channels : {1, 2, 6}) {
      const Audio a = Tone(rate, channels, GetParam(), 2000);
      WriteWav(scratch / "a.wav", a);
      const Audio b = ReadAudio(scratch / "a.wav");
      EXPECT_EQ(b.sample_rate_hz, rate);
      EXPECT_EQ(b.channels, channels);
      EXPECT_EQ(b.encoding, GetParam());
      ASSERT_EQ(b.samples, a.samples) << rate << " Hz, " << channels << " ch";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Encodings, WavRoundTrip,
                         ::testing::Values(SampleEncoding::kPcm16, SampleEncoding::kPcm24,
                                           SampleEncoding::kFloat32),
                         [](const auto& p) { return std::string(SampleEncodingName(p.param)); });

TEST(Wav, BroadcastTimeReferenceRoundTrips) {
  ScratchDir scratch;
  Audio a = Tone(48000, 1, SampleEncoding::kPcm24, 480);
  BroadcastInfo bext;
  bext.description = "take s001_neutral";
  bext.originator = "facemo-capture";
  bext.origination_date = "2026-12-13";
  bext.origination_time = "10:00:00";
  bext.time_reference = 10ull * 3600 * 48000 + 12345;  // 10:00:00 plus 12345 samples
  bext.coding_history = "A=PCM,F=48000,W=24,M=mono";
  a.bext = bext;
  WriteWav(scratch / "b.wav", a);
  const Audio b = ReadAudio(scratch / "b.wav");
  ASSERT_TRUE(b.bext.has_value());
  EXPECT_EQ(b.bext->time_reference, bext.time_reference);
  EXPECT_EQ(b.bext->description, bext.description);
  EXPECT_EQ(b.bext->originator, bext.originator);
  EXPECT_EQ(b.bext->origination_date, bext.origination_date);
  EXPECT_EQ(b.samples, a.samples);
  // A time reference past 2^32 samples (over a day at 48 kHz needs only 33 bits).
  a.bext->time_reference = (1ull << 32) + 7;
  WriteWav(scratch / "c.wav", a);
  EXPECT_EQ(ReadAudio(scratch / "c.wav").bext->time_reference, (1ull << 32) + 7);
  EXPECT_FALSE(ReadAudio(scratch / "c.wav").bext->coding_history.empty());
}

// mediainfo (Debian's mediainfo) reports the time references facemo writes as facemo reads
// them: a Broadcast WAV's bext TimeReference (its "Delay", seconds since midnight, from samples)
// and an MP4's tmcd timecode (the performer's video, written through FFmpeg).
TEST(MediaInterop, MediainfoReadsTheBwfTimeReferenceAndTheMp4Timecode) {
  if (!ProgramAvailable("mediainfo"))
    GTEST_SKIP() << "mediainfo is not installed (./facemo installs it)";
  ScratchDir scratch;
  auto report = [](const std::filesystem::path& file) {
    const auto r = RunProcess({"mediainfo", "--Output=JSON", file.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out)["media"]["track"];
  };
  auto track = [](const nlohmann::json& tracks, const std::string& type) {
    for (const auto& t : tracks)
      if (t.value("@type", "") == type) return t;
    return nlohmann::json();
  };
  // 10:00:00 and an odd one (13:46:40.1234 at 44.1 kHz), each written by facemo's WriteWav.
  for (const auto& [rate, reference] :
       std::vector<std::pair<int, uint64_t>>{{48000, 1728000000}, {44100, 2186502345}}) {
    Audio a;
    a.sample_rate_hz = rate;
    a.samples.assign(static_cast<size_t>(rate) / 10, 0.25f);
    a.bext = BroadcastInfo{};
    a.bext->time_reference = reference;
    a.bext->originator = "facemo-capture";
    const auto path = scratch / ("bwf" + std::to_string(rate) + ".wav");
    WriteWav(path, a);
    const auto audio = track(report(path), "Audio");
    ASSERT_TRUE(audio.contains("Delay")) << audio.dump();
    EXPECT_EQ(audio.value("Delay_Source", ""), "Container (bext)");
    EXPECT_NEAR(std::stod(audio["Delay"].get<std::string>()), static_cast<double>(reference) / rate,
                1e-3)
        << audio.dump();
    EXPECT_DOUBLE_EQ(ReadMediaTimecode(path)->audio_start_s, static_cast<double>(reference) / rate);
  }
  const std::filesystem::path video =
      std::filesystem::path(FACEMO_SOURCE_DIR) / "fixtures/session/s026_neutral/video.mp4";
  const auto other = track(report(video), "Other");
  const auto ours = ReadMediaTimecode(video);
  ASSERT_TRUE(ours);
  EXPECT_EQ(other.value("TimeCode_FirstFrame", ""), ours->label) << other.dump();
}

TEST(WavReal, ReadsRealRecordings) {
  FACEMO_REQUIRE_SHARED(wav, "av/test1.wav");
  const AudioInfo info = ReadAudioInfo(wav);
  EXPECT_EQ(info.sample_rate_hz, 32000);
  EXPECT_EQ(info.channels, 2);
  EXPECT_NEAR(static_cast<double>(info.frame_count) / info.sample_rate_hz, 10.0, 0.1);
  const Audio a = ReadAudio(wav);
  EXPECT_EQ(a.frame_count(), info.frame_count);
  FACEMO_REQUIRE_SHARED(flac, "align/mfa-tests/61-70968-0000.flac");
  EXPECT_NEAR(ReadAudio(flac).duration_s(), 4.9, 0.1);
}

TEST(Wav, BadInputFailsWithTheFileName) {
  ScratchDir scratch;
  std::ofstream(scratch / "junk.wav") << "RIFF....WAVEjunk";
  try {
    ReadAudio(scratch / "junk.wav");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.wav"), std::string::npos);
  }
  // A WAV cut in the middle of its data: libsndfile reports the frames present, never more.
  const Audio a = Tone(48000, 2, SampleEncoding::kPcm16, 4800);
  WriteWav(scratch / "full.wav", a);
  std::ifstream in(scratch / "full.wav", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  bytes.resize(bytes.size() / 2);
  std::ofstream(scratch / "half.wav", std::ios::binary) << bytes;
  const Audio half = ReadAudio(scratch / "half.wav");
  EXPECT_LT(half.frame_count(), 4800);
  EXPECT_GT(half.frame_count(), 2000);
  for (size_t i = 0; i < half.samples.size(); ++i) ASSERT_EQ(half.samples[i], a.samples[i]);
}

}  // namespace
}  // namespace facemo
