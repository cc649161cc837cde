// facemo-sync against known offsets and drifts: synthetic signals made by an exact resampler, the
// performer's reference videos, real media with codec delay, a clip cut from a real recording.
#include "preprocess/sync.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "core/error.h"
#include "core/json_io.h"
#include "core/media.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "core/timecode.h"
#include "core/video.h"
#include "core/wav.h"
#include "tests/support/testing.h"

namespace facemo::preprocess {
namespace {

using facemo::testing::ScratchDir;

// Reference implementation for the tests: other[n] = ref(offset + n / (fs (1 + d))), evaluated by
// a 64-lobe Lanczos-windowed sinc (band-limited signals: exact to ~1e-4).
std::vector<float> Place(const std::vector<float>& x, double fs, double offset_s, double drift,
                         size_t n_out) {
  std::vector<float> y(n_out);
  for (size_t n = 0; n < n_out; ++n) {
    const double t = (offset_s + static_cast<double>(n) / (fs * (1 + drift))) * fs;
    const int64_t c = static_cast<int64_t>(std::floor(t));
    double s = 0;
    for (int64_t k = c - 31; k <= c + 32; ++k) {
      if (k < 0 || k >= static_cast<int64_t>(x.size())) continue;
      const double u = t - static_cast<double>(k);
      const double w = std::fabs(u) < 1e-12 ? 1
                                            : 32 * std::sin(M_PI * u) * std::sin(M_PI * u / 32) /
                                                  (M_PI * M_PI * u * u);
      s += x[static_cast<size_t>(k)] * w;
    }
    y[n] = static_cast<float>(s);
  }
  return y;
}

// Coloured noise with silent stretches, like speech with pauses.
std::vector<float> SpeechLike(size_t n, uint32_t seed) {
  std::mt19937 g(seed);
  std::normal_distribution<float> nd(0.0f, 0.1f);
  std::vector<float> x(n);
  float p = 0.0f;
  for (size_t i = 0; i < n; ++i) {
    p = 0.8f * p + nd(g);
    const bool pause = (i / 24000) % 5 == 3;  // 0.5 s of every 2.5 s is near silence
    x[i] = pause ? 0.01f * p : p;
  }
  return x;
}

TEST(Sync, RecoversOffsetAndDriftOfSyntheticSignals) {
  const int fs = 48000;
  const std::vector<float> ref = SpeechLike(fs * 12, 1);
  for (const auto& [offset, drift_ppm] :
       std::vector<std::pair<double, double>>{{0.7321, 40.0}, {2.25, -55.5}, {0.0, 0.0}}) {
    SCOPED_TRACE(offset);
    std::vector<float> other = Place(ref, fs, offset, drift_ppm * 1e-6, fs * 8);
    std::mt19937 g(7);
    std::normal_distribution<float> noise(0.0f, 0.005f);
    for (float& v : other) v = 0.5f * v + noise(g);  // other gain, room noise
    const SyncResult r = SyncSignals(ref, other, fs);
    EXPECT_NEAR(r.offset_samples, offset * fs, 0.1);  // a tenth of a sample
    ASSERT_TRUE(r.drift_measured);
    EXPECT_NEAR(r.drift_ppm, drift_ppm, 1.0);
    EXPECT_GT(r.confidence, 2.0);
  }
}

TEST(Sync, FindsAShortClipInALongRecordingAndOneThatStartsEarlier) {
  const int fs = 48000;
  const std::vector<float> ref = SpeechLike(fs * 60, 2);
  // A 1.5 s clip from 41.3 s: OTHER much shorter than REF.
  std::vector<float> clip(ref.begin() + std::lround(41.3 * fs),
                          ref.begin() + std::lround(42.8 * fs));
  SyncResult r = SyncSignals(ref, clip, fs);
  EXPECT_NEAR(r.offset_s, 41.3, 0.5 / fs);
  EXPECT_FALSE(r.candidates.empty());
  // OTHER starting 0.4 s before REF: a negative offset.
  std::vector<float> early(static_cast<size_t>(std::lround(0.4 * fs)), 0.0f);
  early.insert(early.end(), ref.begin(), ref.begin() + 5 * fs);
  r = SyncSignals(ref, early, fs);
  EXPECT_NEAR(r.offset_s, -0.4, 0.5 / fs);
}

TEST(Sync, SilenceIsAnErrorNotAGuess) {
  const std::vector<float> silent(48000, 0.0f), ref = SpeechLike(48000 * 2, 3);
  EXPECT_THROW(SyncSignals(ref, silent, 48000), Error);
}

// The performer's takes: take.wav against its video's own sound (AAC, another gain, room noise,
// 60 Hz hum, its own clock): within one audio sample and 5 ppm of the truth.
TEST(SyncPerformer, RecoversEveryVideoOffsetAndDrift) {
  const std::filesystem::path session = FACEMO_TEST_SESSION;
  if (!std::filesystem::exists(session / "performer.json"))
    GTEST_SKIP() << "the performer session was not made (festival missing?)";
  int takes = 0;
  for (const auto& take : ListTakeFolders(session)) {
    SCOPED_TRACE(take.filename().string());
    const nlohmann::json truth = ReadJsonFile(take / "truth" / "video_sync.json");
    // The camera's timecode track places the video to within a frame, the sound to a sample;
    // the sound alone finds the same.
    const SyncResult r = SyncFiles(take / "take.wav", take / "video.mp4");
    EXPECT_EQ(r.method, "timecode+gcc-phat");
    ASSERT_TRUE(r.other_timecode.has_value());
    EXPECT_EQ(r.other_timecode->label, truth["video_timecode"].get<std::string>());
    EXPECT_NEAR(r.offset_s, truth["offset_s"].get<double>(), 1.0 / 48000);
    ASSERT_TRUE(r.drift_measured);
    EXPECT_NEAR(r.drift_ppm, truth["drift_ppm"].get<double>(), 5.0);
    SyncOptions blind;
    blind.use_timecode = false;
    const SyncResult s = SyncFiles(take / "take.wav", take / "video.mp4", blind);
    EXPECT_EQ(s.method, "gcc-phat");
    EXPECT_NEAR(s.offset_s, truth["offset_s"].get<double>(), 1.0 / 48000);
    EXPECT_NEAR(s.drift_ppm, truth["drift_ppm"].get<double>(), 5.0);
    ++takes;
  }
  EXPECT_EQ(takes, 8);
}

// test1.mp3 is test1.wav through an MP3 encoder, which adds 1105 samples of delay (declared in
// its header). FFmpeg drops the delay it knows of: the contents align. Decoded without dropping
// it, sync finds exactly the declared delay.
TEST(SyncReal, Mp3CodecDelay) {
  FACEMO_REQUIRE_SHARED(wav, "av/test1.wav");
  FACEMO_REQUIRE_SHARED(mp3, "av/test1.mp3");
  SyncResult r = SyncFiles(wav, mp3);
  EXPECT_NEAR(r.offset_s, 0.0, 1.0 / 32000);
  SyncOptions raw;
  raw.keep_codec_delay = true;
  r = SyncFiles(wav, mp3, raw);
  EXPECT_NEAR(r.other_start_time_s, 1105.0 / 32000, 1e-6);
  EXPECT_NEAR(r.offset_s, -r.other_start_time_s, 1.0 / 32000);  // the priming samples come first
  EXPECT_GT(r.confidence, 2.0);
}

// A clip cut from creative_common.mp4's sound at a known sample is found exactly.
TEST(SyncReal, ClipOfARealVideoIsLocatedExactly) {
  FACEMO_REQUIRE_SHARED(mp4, "av/creative_common.mp4");
  ScratchDir scratch;
  const DecodedAudio full = DecodeAudio(mp4, 48000);
  Audio clip;
  clip.sample_rate_hz = 48000;
  clip.encoding = SampleEncoding::kFloat32;
  const size_t start = 40000;  // 0.8333 s
  clip.samples.assign(full.samples.begin() + static_cast<long>(start),
                      full.samples.begin() + static_cast<long>(start + 48000));
  WriteWav(scratch / "clip.wav", clip);
  const SyncResult r = SyncFiles(mp4, scratch / "clip.wav");
  EXPECT_NEAR(r.offset_samples, static_cast<double>(start), 0.05);
  EXPECT_GT(r.confidence, 2.0);
}

TEST(SyncCli, WritesSyncJsonAndFailsClearly) {
  FACEMO_REQUIRE_SHARED(wav, "av/test1.wav");
  FACEMO_REQUIRE_SHARED(mp3, "av/test1.mp3");
  ScratchDir scratch;
  const auto r = facemo::testing::RunFacemo(
      "sync", {wav.string(), mp3.string(), "-o", (scratch / "sync.json").string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = ReadJsonFile(scratch / "sync.json");
  EXPECT_EQ(j["format"], "facemo-sync");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(nlohmann::json::parse(r.out)["offset_s"], j["offset_s"]);
  const SyncResult back = SyncFromJson(j, "sync.json");
  EXPECT_DOUBLE_EQ(back.offset_s, j["offset_s"].get<double>());
  const auto bad =
      facemo::testing::RunFacemo("sync", {wav.string(), (scratch / "none.mp4").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("none.mp4"), std::string::npos) << bad.err;
  EXPECT_EQ(
      facemo::testing::RunFacemo("sync", {wav.string(), mp3.string(), "--window", "0"}).exit_code,
      2);
}

// Two Broadcast WAVs with time references: the rig clock decides, no correlation needed.
TEST(Sync, UsesBroadcastWavTimeReferences) {
  ScratchDir scratch;
  Audio a;
  a.sample_rate_hz = 48000;
  a.samples = SpeechLike(48000, 4);
  a.bext = BroadcastInfo{};
  a.bext->time_reference = 48000ull * 36000;
  WriteWav(scratch / "a.wav", a);
  a.bext->time_reference += 12345;
  WriteWav(scratch / "b.wav", a);
  const SyncResult r = SyncFiles(scratch / "a.wav", scratch / "b.wav");
  EXPECT_EQ(r.method, "timecode");
  EXPECT_NEAR(r.offset_samples, 12345.0, 1e-6);
}

// A camera jammed to the rig's clock: the video's MOV/MP4 timecode track labels its first frame,
// REF is a Broadcast WAV whose time reference is the rig's. The line the video hears is said twice
// in REF, five seconds apart, so the sound alone cannot tell which; the timecode can, and the
// correlation then places it to a fraction of a sample.
struct TimecodedVideo {
  std::filesystem::path ref, video;
  double true_offset_s = 0.0;
  std::string label;     // the video's first-frame timecode
  double label_s = 0.0;  // its instant, seconds since midnight, by facemo's own timecode code
};

TimecodedVideo MakeTimecodedVideo(const ScratchDir& scratch, bool same_sound) {
  const int fs = 48000;
  const std::vector<float> line = SpeechLike(fs * 3, 21);
  std::vector<float> ref(fs * 12);
  std::mt19937 g(22);
  std::normal_distribution<float> floor_noise(0.0f, 1e-4f);
  for (float& v : ref) v = floor_noise(g);
  for (size_t k = 0; k < line.size(); ++k) ref[fs * 1 + k] += line[k], ref[fs * 6 + k] += line[k];
  Audio a;
  a.sample_rate_hz = fs;
  a.encoding = SampleEncoding::kPcm24;
  a.samples = ref;
  a.bext = BroadcastInfo{};
  a.bext->time_reference = 36000ull * fs;  // 10:00:00.000
  TimecodedVideo t;
  t.ref = scratch / "take.wav";
  t.video = scratch / "camera.mov";
  WriteWav(t.ref, a);

  t.true_offset_s = 6.25 + 0.37 / fs;  // inside the second saying, off the sample grid
  Audio v;
  v.sample_rate_hz = fs;
  v.samples =
      same_sound ? Place(ref, fs, t.true_offset_s, 0.0, fs * 5 / 2) : SpeechLike(fs * 5 / 2, 23);
  std::normal_distribution<float> hum(0.0f, 0.002f);
  for (float& x : v.samples) x = 0.6f * x + hum(g);
  // The frame the video starts in, at 29.97 drop-frame: the label is up to a frame early.
  const int64_t frame =
      static_cast<int64_t>(std::floor((36000.0 + t.true_offset_s) * 30000 / 1001));
  const Timecode tc = Timecode::FromFrameNumber(frame, TimecodeStandard::k2997Drop);
  t.label = tc.ToString();
  t.label_s = tc.ToSeconds();
  VideoSpec spec;
  spec.width = 64;
  spec.height = 48;
  spec.timecode = t.label;
  WriteMp4(
      t.video, spec, 75,
      [](int64_t k, unsigned char* bgr) { std::fill(bgr, bgr + 64 * 48 * 3, k); }, v);
  return t;
}

TEST(SyncTimecode, ReadsTheContainerTimecodeAsFacemoCountsIt) {
  ScratchDir scratch;
  const TimecodedVideo t = MakeTimecodedVideo(scratch, true);
  const auto tc = ReadMediaTimecode(t.video);
  ASSERT_TRUE(tc.has_value());
  EXPECT_EQ(tc->source, "container");
  EXPECT_EQ(tc->label, t.label);
  EXPECT_NE(t.label.find(';'), std::string::npos) << "drop-frame label expected: " << t.label;
  EXPECT_NEAR(tc->frame_rate, 30000.0 / 1001.0, 1e-9);
  EXPECT_NEAR(tc->audio_start_s, t.label_s, 1e-9);  // FFmpeg's count and facemo's agree
  const auto bwf = ReadMediaTimecode(t.ref);
  ASSERT_TRUE(bwf.has_value());
  EXPECT_EQ(bwf->source, "bext");
  EXPECT_DOUBLE_EQ(bwf->audio_start_s, 36000.0);
  EXPECT_EQ(bwf->tolerance_s, 0.0);
}

TEST(SyncTimecode, TimecodePicksTheSayingAndGccPhatPlacesItToASample) {
  ScratchDir scratch;
  const TimecodedVideo t = MakeTimecodedVideo(scratch, true);
  SyncOptions no_tc;
  no_tc.use_timecode = false;
  const SyncResult blind = SyncFiles(t.ref, t.video, no_tc);
  EXPECT_EQ(blind.method, "gcc-phat");
  EXPECT_LT(blind.confidence, 1.5) << "the line is said twice: the sound alone is ambiguous";
  bool both = false;
  for (const auto& c : blind.candidates)
    both = both || std::fabs(c.offset_s - (t.true_offset_s - 5.0)) < 1e-3;
  EXPECT_TRUE(both) << "the first saying should be a candidate";

  const SyncResult r = SyncFiles(t.ref, t.video);
  EXPECT_EQ(r.method, "timecode+gcc-phat");
  ASSERT_TRUE(r.timecode_offset_s.has_value());
  EXPECT_NEAR(*r.timecode_offset_s, t.label_s - 36000.0, 1e-9);
  EXPECT_LE(*r.timecode_offset_s, t.true_offset_s);  // a frame label is the frame's start
  EXPECT_GT(*r.timecode_offset_s, t.true_offset_s - 1001.0 / 30000.0);
  EXPECT_NEAR(r.offset_samples, t.true_offset_s * 48000, 1.0);
  EXPECT_GT(r.confidence, 2.0);
  std::printf(
      "timecode %.3f ms early; timecode+gcc-phat error %.3f samples, confidence %.1f; "
      "sound alone: confidence %.2f\n",
      (t.true_offset_s - *r.timecode_offset_s) * 1e3, r.offset_samples - t.true_offset_s * 48000,
      r.confidence, blind.confidence);

  // The same from the command line, and the timecodes are in sync.json.
  const auto cli = facemo::testing::RunFacemo(
      "sync", {t.ref.string(), t.video.string(), "-o", (scratch / "sync.json").string()});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const nlohmann::json j = ReadJsonFile(scratch / "sync.json");
  EXPECT_EQ(j["method"], "timecode+gcc-phat");
  EXPECT_EQ(j["timecode"]["other"]["label"], t.label);
  EXPECT_EQ(j["timecode"]["ref"]["source"], "bext");
  const SyncResult back = SyncFromJson(j, "sync.json");
  ASSERT_TRUE(back.other_timecode.has_value());
  EXPECT_EQ(back.other_timecode->label, t.label);
  EXPECT_DOUBLE_EQ(*back.timecode_offset_s, *r.timecode_offset_s);

  // --strict (what facemo-batch runs): the sound alone is refused, with sync.json still written
  // for the technician to look at its candidates; with the timecode it passes.
  const auto blind_cli =
      facemo::testing::RunFacemo("sync", {t.ref.string(), t.video.string(), "--no-timecode",
                                          "--strict", "-o", (scratch / "blind.json").string()});
  EXPECT_EQ(blind_cli.exit_code, 1) << blind_cli.err;
  EXPECT_NE(blind_cli.err.find("ambiguous offset"), std::string::npos) << blind_cli.err;
  EXPECT_NE(blind_cli.err.find(t.video.string()), std::string::npos) << blind_cli.err;
  EXPECT_TRUE(ReadJsonFile(scratch / "blind.json")["ambiguous"].get<bool>());
  const auto strict_cli = facemo::testing::RunFacemo(
      "sync",
      {t.ref.string(), t.video.string(), "--strict", "-o", (scratch / "strict.json").string()});
  EXPECT_EQ(strict_cli.exit_code, 0) << strict_cli.err;
}

TEST(SyncTimecode, UnconfirmedBySoundTheTimecodeAloneIsTheAnswerAndSaysSo) {
  ScratchDir scratch;
  const TimecodedVideo t = MakeTimecodedVideo(scratch, false);  // the camera heard other sound
  const auto cli = facemo::testing::RunFacemo(
      "sync", {t.ref.string(), t.video.string(), "-o", (scratch / "sync.json").string()});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_NE(cli.err.find("timecode alone"), std::string::npos) << cli.err;
  const nlohmann::json j = ReadJsonFile(scratch / "sync.json");
  EXPECT_EQ(j["method"], "timecode");
  EXPECT_NEAR(j["offset_s"].get<double>(), t.label_s - 36000.0, 1e-9);
  EXPECT_TRUE(j["ambiguous"].get<bool>());
}

TEST(SyncTimecode, NearRestrictsTheSearch) {
  ScratchDir scratch;
  const TimecodedVideo t = MakeTimecodedVideo(scratch, true);
  SyncOptions o;
  o.use_timecode = false;
  o.near_s = t.true_offset_s - 5.0 + 0.01;  // "it was the first take of the line"
  o.near_radius_s = 0.05;
  const SyncResult r = SyncFiles(t.ref, t.video, o);
  EXPECT_NEAR(r.offset_samples, (t.true_offset_s - 5.0) * 48000, 1.0);
  o.near_s = 100.0;
  EXPECT_THROW(SyncFiles(t.ref, t.video, o), Error);
  o.near_radius_s = 0.0;
  EXPECT_THROW(o.Check(), UsageError);
}

}  // namespace
}  // namespace facemo::preprocess
