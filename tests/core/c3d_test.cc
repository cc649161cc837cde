#include "core/c3d.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "core/error.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

// A deterministic take-like C3D with every feature the writer handles: gaps, flagged samples,
// analog channels, events, and a vendor parameter group that must survive.
C3dFile MakeSynthetic(int markers, int64_t frames, int analog_channels = 2, int spf = 4) {
  C3dFile f;
  for (int m = 0; m < markers; ++m) f.points.labels.push_back("M" + std::to_string(m));
  f.points.rate_hz = 120.0;
  f.points.first_frame = 1;
  f.points.Resize(frames);
  for (int64_t t = 0; t < frames; ++t) {
    for (int m = 0; m < markers; ++m) {
      const size_t s = f.points.sample_index(t, m);
      if ((t + 3 * m) % 97 == 5) continue;  // gap: stays occluded
      f.points.set_position(t, m,
                            Eigen::Vector3f(100.0f * std::sin(0.01f * t + m), 50.0f + m,
                                            1500.0f - 0.25f * static_cast<float>(t % 400)));
      f.points.flags[s] = 0;
      f.points.residuals_mm[s] = 0.01f * static_cast<float>(1 + (t + m) % 200);
      f.points.camera_masks[s] = static_cast<uint8_t>(1 + (t + m) % 100);
      if ((t + m) % 53 == 7) f.points.flags[s] = kSampleOccluded | kSampleFilled;
      if ((t + m) % 61 == 9) f.points.flags[s] = kSampleOccluded | kSampleInterpolated;
    }
  }
  f.point_scale = -0.01;
  f.analog_channel_count = analog_channels;
  f.analog_samples_per_frame = analog_channels ? spf : 0;
  f.analog_raw.resize(static_cast<size_t>(frames) * analog_channels * (analog_channels ? spf : 0));
  for (size_t i = 0; i < f.analog_raw.size(); ++i)
    f.analog_raw[i] = static_cast<float>(static_cast<int>(i % 2001) - 1000);
  if (analog_channels) {
    std::vector<std::string> labels;
    for (int c = 0; c < analog_channels; ++c) labels.push_back("A" + std::to_string(c));
    f.parameters.Set("ANALOG", C3dParameter::Strings("LABELS", labels));
    f.parameters.Set("ANALOG",
                     C3dParameter::Floats("SCALE", std::vector<float>(analog_channels, 0.5f)));
    f.parameters.Set("ANALOG",
                     C3dParameter::Int16s("OFFSET", std::vector<int>(analog_channels, 10)));
    f.parameters.Set("ANALOG", C3dParameter::Floats("GEN_SCALE", {2.0f}));
  }
  f.parameters.Set("VENDOR", C3dParameter::Strings("NOTE", {"kept as written"}));
  f.parameters.Set("VENDOR", C3dParameter::Floats("MATRIX", {1, 2, 3, 4, 5, 6}, {3, 2}));
  f.events.push_back({EventKind::kTakeStart, 0.0, "", "", "", ""});
  f.events.push_back({EventKind::kMark, 1.25, "Foot Strike", "Left", "subject1", "pedal"});
  return f;
}

// Positions agree within tol (mm) wherever both have a position; flags agree exactly.
void ExpectSameMarkers(const MarkerTrajectories& a, const MarkerTrajectories& b, float tol) {
  ASSERT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.frame_count, b.frame_count);
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_NEAR(a.rate_hz, b.rate_hz, 1e-4);
  int mismatched_flags = 0;
  float worst = 0.0f;
  for (size_t s = 0; s < a.flags.size(); ++s) {
    mismatched_flags += a.flags[s] != b.flags[s];
    if (!SampleHasPosition(a.flags[s]) || !SampleHasPosition(b.flags[s])) continue;
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, std::fabs(a.positions_mm[3 * s + k] - b.positions_mm[3 * s + k]));
  }
  EXPECT_EQ(mismatched_flags, 0);
  EXPECT_LE(worst, tol);
}

// ---- Real files ----------------------------------------------------------------------------

TEST(C3dReal, EveryFileReads) {
  FACEMO_REQUIRE_SHARED(dir, "c3d");
  int read = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".c3d") continue;
    SCOPED_TRACE(entry.path().string());
    C3dFile f;
    ASSERT_NO_THROW(f = ReadC3d(entry.path()));
    EXPECT_GT(f.points.marker_count(), 0);
    EXPECT_GT(f.points.frame_count, 0);
    EXPECT_GT(f.points.rate_hz, 0.0);
    f.points.Validate(entry.path().string());
    ++read;
  }
  EXPECT_EQ(read, 13);
}

// c3d.org's sample01 stored six ways must decode to one trial.
TEST(C3dReal, Eb015SixEncodingsAgree) {
  FACEMO_REQUIRE_SHARED(dir, "c3d");
  const char* names[] = {"Eb015pi", "Eb015pr", "Eb015si", "Eb015sr", "Eb015vi", "Eb015vr"};
  const C3dFile reference = ReadC3d(dir / "Eb015pr.c3d");
  ASSERT_EQ(reference.points.marker_count(), 26);
  ASSERT_EQ(reference.points.frame_count, 450);
  // Marker 1 at frames 1, 101, 450 (values published with the sample, ~0.01 mm rounding).
  EXPECT_NEAR(reference.points.position(0, 0).x(), 248.583, 0.01);
  EXPECT_NEAR(reference.points.position(0, 0).y(), 226.833, 0.01);
  EXPECT_NEAR(reference.points.position(0, 0).z(), 37.417, 0.01);
  EXPECT_NEAR(reference.points.position(100, 0).x(), 250.667, 0.01);
  EXPECT_NEAR(reference.points.position(449, 0).y(), 2248.0, 0.01);
  const AnalogChannels ref_analog = DecodeAnalog(reference);
  for (const char* name : names) {
    SCOPED_TRACE(name);
    const C3dFile f = ReadC3d(dir / (std::string(name) + ".c3d"));
    EXPECT_EQ(f.processor, name[5] == 'p'   ? C3dProcessor::kIntel
                           : name[5] == 's' ? C3dProcessor::kMips
                                            : C3dProcessor::kDec);
    // Integer files hold round(value / scale): within half the scale quantum of the float ones.
    const float quantum = static_cast<float>(std::fabs(f.point_scale));
    ExpectSameMarkers(reference.points, f.points, 0.5f * quantum + 1e-3f);
    const AnalogChannels a = DecodeAnalog(f);
    ASSERT_EQ(a.values.size(), ref_analog.values.size());
    for (size_t i = 0; i < a.values.size(); i += 97)
      EXPECT_NEAR(a.values[i], ref_analog.values[i], 1e-3) << i;
    EXPECT_EQ(f.events.size(), 3u);
  }
}

// BTK's badParameterOffset.c3d: values from BTK's own test.
TEST(C3dReal, BadParameterOffsetRecovers) {
  FACEMO_REQUIRE_SHARED(path, "c3d/badParameterOffset.c3d");
  const C3dFile f = ReadC3d(path);
  ASSERT_EQ(f.points.marker_count(), 41);
  EXPECT_EQ(f.points.labels[0], "Point    1");
  EXPECT_EQ(f.points.labels[40], "Point   41");
  EXPECT_EQ(f.points.first_frame, 1);
  EXPECT_EQ(f.points.frame_count, 111);
  EXPECT_DOUBLE_EQ(f.points.rate_hz, 250.0);
  EXPECT_FLOAT_EQ(f.points.position(0, 0).x(), 168.093002f);
  EXPECT_FLOAT_EQ(f.points.position(10, 29).y(), 731.903015f);
  EXPECT_FALSE(f.warnings.empty());
}

TEST(C3dReal, ViconMarkersAnalogs) {
  FACEMO_REQUIRE_SHARED(path, "c3d/vicon-markers_analogs.c3d");
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.points.marker_count(), 51);
  EXPECT_EQ(f.points.frame_count, 580);
  EXPECT_EQ(f.analog_channel_count, 38);
  EXPECT_EQ(f.points.labels[0].find(':') != std::string::npos, true);  // subject:label
  // Vicon writes residual 0 for measured markers: they must not be read as computed.
  size_t computed = 0;
  for (uint8_t fl : f.points.flags) computed += (fl & (kSampleFilled | kSampleInterpolated)) != 0;
  EXPECT_EQ(computed, 0u);
}

TEST(C3dReal, ParameterOverflowAndDecFirstFrameZero) {
  FACEMO_REQUIRE_SHARED(overflow, "c3d/parameterOverflow.c3d");
  FACEMO_REQUIRE_SHARED(dec0, "c3d/dec-first-frame-zero.c3d");
  EXPECT_EQ(ReadC3d(overflow).points.marker_count(), 142);
  const C3dFile f = ReadC3d(dec0);
  EXPECT_EQ(f.processor, C3dProcessor::kDec);
  EXPECT_EQ(f.points.first_frame, 0);
}

// A float file as ezc3d rewrites it: the fourth word of a measured point is a REAL of 32768 and
// above when camera bit 7 is set (63488.0 = 0xF800). The specification: the word is converted to
// an integer, negative means invalid; so these are measured, as in the original (Eb015pr, PC
// float: 226 of 11700 samples are gaps, 1.9 %).
TEST(C3dReal, FloatResidualWordsOf32768AndAboveAreMeasured) {
  FACEMO_REQUIRE_SHARED(source, "c3d/Eb015pr.c3d");
  std::string bytes = facemo::testing::ReadFileBytes(source);
  auto u16 = [&](size_t at) {
    uint16_t v;
    std::memcpy(&v, bytes.data() + at, 2);
    return size_t{v};
  };
  const size_t points = u16(2), analog = u16(4), frames = u16(8) - u16(6) + 1;
  const size_t data = (u16(16) - 1) * 512, frame_words = 4 * points + analog;
  size_t patched = 0;
  for (size_t f = 0; f < frames; ++f)
    for (size_t m = 0; m < points; ++m) {
      const size_t at = data + 4 * (f * frame_words + 4 * m + 3);
      float w;
      std::memcpy(&w, bytes.data() + at, 4);
      if (w < 0) continue;
      w = static_cast<float>(0xF800 | (static_cast<int>(w) & 0xff));
      std::memcpy(bytes.data() + at, &w, 4);
      ++patched;
    }
  ScratchDir dir;
  std::ofstream(dir / "ezc3d-shape.c3d", std::ios::binary) << bytes;
  const C3dFile original = ReadC3d(source), rewritten = ReadC3d(dir / "ezc3d-shape.c3d");
  size_t gaps = 0;
  for (size_t s = 0; s < original.points.flags.size(); ++s) {
    gaps += (original.points.flags[s] & kSampleOccluded) != 0;
    EXPECT_EQ(rewritten.points.flags[s], original.points.flags[s]) << s;
    EXPECT_EQ(rewritten.points.residuals_mm[s], original.points.residuals_mm[s]) << s;
    if (!(original.points.flags[s] & kSampleOccluded))
      EXPECT_EQ(rewritten.points.camera_masks[s], 0xF8) << s;
  }
  EXPECT_EQ(gaps, 226u);
  EXPECT_EQ(patched, 11700u - 226u);
}

// ANALOG:FORMAT UNSIGNED with ANALOG:OFFSET -32768 in its int16 words (parameterOverflow.c3d):
// the offset is the unsigned 32768. PF1Fz's first sample, counts 32835: -2.99 N, as ezc3d
// reads it (not -2932 N, the signed offset's 65536 counts off).
TEST(C3dReal, UnsignedAnalogFormatHasUnsignedOffsets) {
  FACEMO_REQUIRE_SHARED(source, "c3d/parameterOverflow.c3d");
  const C3dFile f = ReadC3d(source);
  const AnalogChannels a = DecodeAnalog(f);
  const auto c = std::find(a.labels.begin(), a.labels.end(), "PF1Fz") - a.labels.begin();
  ASSERT_LT(static_cast<size_t>(c), a.labels.size());
  EXPECT_EQ(f.analog_raw[static_cast<size_t>(c)], 32835.0f);
  EXPECT_NEAR(a.values[static_cast<size_t>(c)], -2.99, 0.01);
}

// A facemo C3D (FACEMO:FLAGS_IN_MASK = 1) rewritten by a tool that zeroes the residual bytes and
// keeps the camera masks: the masks must not be read as provenance flags. Every sample comes
// back measured, with its camera mask, and a warning says why.
TEST(C3d, ProvenanceFlagsThatNoLongerFollowTheParameterAreNotBelieved) {
  ScratchDir dir;
  const C3dFile original = MakeSynthetic(3, 200, 0);
  WriteC3d(dir / "facemo.c3d", original);
  ASSERT_TRUE(ReadC3d(dir / "facemo.c3d").warnings.empty());
  std::string bytes = facemo::testing::ReadFileBytes(dir / "facemo.c3d");
  uint16_t data_start = 0;
  std::memcpy(&data_start, bytes.data() + 16, 2);
  const size_t data = (size_t{data_start} - 1) * 512;
  for (size_t s = 0; s < original.points.flags.size(); ++s) {
    const size_t at = data + 16 * s + 12;
    float w;
    std::memcpy(&w, bytes.data() + at, 4);
    if (w < 0) continue;
    w = static_cast<float>(static_cast<int>(w) & 0xff00);
    std::memcpy(bytes.data() + at, &w, 4);
  }
  std::ofstream(dir / "rewritten.c3d", std::ios::binary) << bytes;
  const C3dFile back = ReadC3d(dir / "rewritten.c3d");
  ASSERT_EQ(back.warnings.size(), 1u);
  EXPECT_NE(back.warnings[0].find("no facemo provenance flags"), std::string::npos)
      << back.warnings[0];
  for (size_t s = 0; s < original.points.flags.size(); ++s) {
    if (original.points.flags[s] == kSampleOccluded) continue;  // a gap stays a gap
    EXPECT_EQ(back.points.flags[s], 0) << s;
    if (original.points.flags[s] == 0)
      EXPECT_EQ(back.points.camera_masks[s], original.points.camera_masks[s] & 0x7f) << s;
  }
}

// What facemo writes is what the specification and the common readers expect: POINT:UNITS "mm",
// a POINT:DESCRIPTIONS entry per point, the ANALOG group with USED 0 when there are no channels,
// and no measured sample with residual 0 (which the specification reads as "computed"). A file in
// metres (POINT:UNITS "m") is read in mm.
TEST(C3d, WritesUnitsDescriptionsAnalogAndMeasuredResiduals) {
  ScratchDir dir;
  C3dFile f = MakeSynthetic(3, 50, 0);
  for (auto& fl : f.points.flags)
    if (fl != kSampleOccluded) fl = 0;             // a raw take: every sample measured
  for (auto& r : f.points.residuals_mm) r = 0.0f;  // ... with residuals a rig reported as 0
  WriteC3d(dir / "raw.c3d", f);
  const C3dFile back = ReadC3d(dir / "raw.c3d");
  EXPECT_EQ(back.parameters.Find("POINT", "UNITS")->AsStrings(), std::vector<std::string>{"mm"});
  EXPECT_EQ(back.parameters.Find("POINT", "DESCRIPTIONS")->AsStrings().size(), 3u);
  ASSERT_NE(back.parameters.Find("ANALOG", "USED"), nullptr);
  EXPECT_EQ(back.parameters.Find("ANALOG", "USED")->AsNumbers(), std::vector<double>{0});
  EXPECT_NE(back.parameters.Find("ANALOG", "RATE"), nullptr);
  EXPECT_EQ(back.parameters.Find("FACEMO", "FLAGS_IN_MASK"), nullptr);
  for (size_t s = 0; s < back.points.flags.size(); ++s) {
    if (back.points.flags[s] == kSampleOccluded) continue;
    EXPECT_EQ(back.points.flags[s], 0) << s;
    EXPECT_GT(back.points.residuals_mm[s], 0.0f) << s << ": a measured sample written as computed";
  }
  // The same file saying metres: coordinates come back x 1000.
  std::string bytes = facemo::testing::ReadFileBytes(dir / "raw.c3d");
  const size_t name = bytes.find("UNITS");
  ASSERT_NE(name, std::string::npos);
  const size_t value = bytes.find("mm", name + 5);
  ASSERT_NE(value, std::string::npos);
  bytes[value + 1] = ' ';
  std::ofstream(dir / "metres.c3d", std::ios::binary) << bytes;
  const C3dFile metres = ReadC3d(dir / "metres.c3d");
  for (size_t i = 0; i < back.points.positions_mm.size(); i += 17)
    EXPECT_FLOAT_EQ(metres.points.positions_mm[i], 1000.0f * back.points.positions_mm[i]) << i;
}

// Read and rewrite keeps every parameter group and parameter; values stay identical.
TEST(C3dReal, RewriteKeepsEveryGroup) {
  FACEMO_REQUIRE_SHARED(dir, "c3d");
  ScratchDir scratch;
  for (const char* name : {"Eb015vi", "Eb015sr", "Gait", "vicon-markers_analogs",
                           "parameterOverflow", "dec-first-frame-zero", "Res16bits"}) {
    SCOPED_TRACE(name);
    const C3dFile in = ReadC3d(dir / (std::string(name) + ".c3d"));
    const auto out_path = scratch / (std::string(name) + ".c3d");
    WriteC3d(out_path, in);
    const C3dFile back = ReadC3d(out_path);
    // Every group comes back; header-only events gain an EVENT group.
    ASSERT_GE(back.parameters.groups.size(), in.parameters.groups.size());
    for (const auto& g : in.parameters.groups) {
      const C3dGroup* bg = back.parameters.FindGroup(g.name);
      ASSERT_NE(bg, nullptr) << g.name;
      for (const auto& p : g.parameters) {
        const C3dParameter* bp = bg->Find(p.name);
        ASSERT_NE(bp, nullptr) << g.name << ":" << p.name;
        // Layout parameters are regenerated; everything else is byte-identical.
        const bool regenerated = g.name == "POINT" || g.name == "EVENT" ||
                                 (g.name == "ANALOG" && (p.name == "USED" || p.name == "RATE")) ||
                                 (g.name == "TRIAL" && p.name.rfind("ACTUAL_", 0) == 0);
        if (!regenerated) {
          EXPECT_EQ(*bp, p) << g.name << ":" << p.name;
        }
      }
    }
    // Written as float: values of int files are kept exactly (int * scale is a float already).
    ExpectSameMarkers(in.points, back.points, 0.0f);
    EXPECT_EQ(back.analog_raw, in.analog_raw);
    EXPECT_EQ(back.events.size(), in.events.size());
  }
}

// ---- Round trips ---------------------------------------------------------------------------

struct Encoding {
  C3dProcessor processor;
  bool float_data;
};

class C3dRoundTrip : public ::testing::TestWithParam<Encoding> {};

TEST_P(C3dRoundTrip, ValuesParametersAndBytes) {
  ScratchDir scratch;
  const C3dFile original = MakeSynthetic(7, 500);
  const C3dWriteOptions options{GetParam().processor, GetParam().float_data};
  WriteC3d(scratch / "a.c3d", original, options);
  const C3dFile a = ReadC3d(scratch / "a.c3d");
  EXPECT_EQ(a.processor, GetParam().processor);
  EXPECT_TRUE(a.warnings.empty());
  // Float data is exact; int16 data is within half the chosen scale quantum.
  const float tol = GetParam().float_data ? 0.0f : 0.5f * static_cast<float>(a.point_scale) + 1e-4f;
  ExpectSameMarkers(original.points, a.points, tol);
  if (GetParam().float_data) {
    for (size_t s = 0; s < original.points.flags.size(); ++s) {
      if (original.points.flags[s] != 0) continue;  // measured samples keep residual and mask
      ASSERT_NEAR(a.points.residuals_mm[s], original.points.residuals_mm[s], 0.005f) << s;
      ASSERT_EQ(a.points.camera_masks[s], original.points.camera_masks[s]) << s;
    }
  }
  EXPECT_EQ(a.analog_raw, original.analog_raw);
  const AnalogChannels analog = DecodeAnalog(a);
  EXPECT_FLOAT_EQ(analog.values[0], (original.analog_raw[0] - 10.0f) * 0.5f * 2.0f);
  EXPECT_DOUBLE_EQ(analog.rate_hz, 480.0);
  ASSERT_NE(a.parameters.Find("VENDOR", "NOTE"), nullptr);
  EXPECT_EQ(a.parameters.Find("VENDOR", "NOTE")->AsStrings()[0], "kept as written");
  EXPECT_EQ(*a.parameters.Find("VENDOR", "MATRIX"), *original.parameters.Find("VENDOR", "MATRIX"));
  ASSERT_EQ(a.events.size(), 2u);
  EXPECT_EQ(a.events[0].kind, EventKind::kTakeStart);
  EXPECT_EQ(a.events[1].label, "Foot Strike");
  EXPECT_EQ(a.events[1].context, "Left");
  EXPECT_NEAR(a.events[1].time_s, 1.25, 1e-5);
  // Written, read, written again: the same bytes.
  WriteC3d(scratch / "b.c3d", a, options);
  const std::string first = facemo::testing::ReadFileBytes(scratch / "a.c3d"),
                    second = facemo::testing::ReadFileBytes(scratch / "b.c3d");
  ASSERT_EQ(first.size(), second.size());
  const auto diff = std::mismatch(first.begin(), first.end(), second.begin());
  EXPECT_TRUE(diff.first == first.end())
      << "first difference at byte " << (diff.first - first.begin());
}

INSTANTIATE_TEST_SUITE_P(
    AllEncodings, C3dRoundTrip,
    ::testing::Values(Encoding{C3dProcessor::kIntel, true}, Encoding{C3dProcessor::kIntel, false},
                      Encoding{C3dProcessor::kDec, true}, Encoding{C3dProcessor::kDec, false},
                      Encoding{C3dProcessor::kMips, true}, Encoding{C3dProcessor::kMips, false}),
    [](const auto& p) {
      return std::string(p.param.processor == C3dProcessor::kIntel ? "Intel"
                         : p.param.processor == C3dProcessor::kDec ? "Dec"
                                                                   : "Mips") +
             (p.param.float_data ? "Float" : "Int");
    });

// POINT:FRAMES and the header hold 16 bits: longer takes use TRIAL:ACTUAL_START/END_FIELD.
TEST(C3d, TakesLongerThan65535Frames) {
  ScratchDir scratch;
  C3dFile f = MakeSynthetic(2, 70000, 0);
  f.points.first_frame = 3;
  WriteC3d(scratch / "long.c3d", f);
  const C3dFile back = ReadC3d(scratch / "long.c3d");
  EXPECT_EQ(back.points.frame_count, 70000);
  EXPECT_EQ(back.points.first_frame, 3);
  ExpectSameMarkers(f.points, back.points, 0.0f);
}

TEST(C3d, TruncatedFileFailsClearlyOrKeepsCompleteFrames) {
  ScratchDir scratch;
  const C3dFile f = MakeSynthetic(3, 200, 0);
  WriteC3d(scratch / "full.c3d", f);
  std::string bytes = facemo::testing::ReadFileBytes(scratch / "full.c3d");
  const size_t header_and_params = bytes.size() - ((200 * 3 * 16 + 511) / 512) * 512;
  bytes.resize(header_and_params + 100 * 48 + 20);  // 100 whole frames and a part
  std::ofstream(scratch / "cut.c3d", std::ios::binary) << bytes;
  try {
    ReadC3d(scratch / "cut.c3d");
    FAIL() << "a truncated file must not read silently";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("100 complete frames"), std::string::npos) << e.what();
  }
  const C3dFile cut = ReadC3d(scratch / "cut.c3d", {.allow_truncated = true});
  EXPECT_EQ(cut.points.frame_count, 100);
  EXPECT_FLOAT_EQ(cut.points.position(99, 2).x(), f.points.position(99, 2).x());
}

TEST(C3d, GarbageNeverCrashes) {
  ScratchDir scratch;
  std::ofstream(scratch / "tiny.c3d", std::ios::binary) << "not a c3d";
  EXPECT_THROW(ReadC3d(scratch / "tiny.c3d"), Error);
  // A real header whose counts claim far more than the file holds: refused before allocating.
  C3dFile f = MakeSynthetic(2, 10, 0);
  WriteC3d(scratch / "ok.c3d", f);
  std::string bytes = facemo::testing::ReadFileBytes(scratch / "ok.c3d");
  bytes[2] = static_cast<char>(0xff);  // header word 2: 65535 points... POINT:USED still says 2
  bytes[8] = static_cast<char>(0xff);  // header word 5: last frame 65535+
  bytes[9] = static_cast<char>(0xff);
  std::ofstream(scratch / "big.c3d", std::ios::binary) << bytes;
  EXPECT_THROW(ReadC3d(scratch / "big.c3d"), Error);
  EXPECT_THROW(ReadC3d(scratch / "missing.c3d"), Error);
}

}  // namespace
}  // namespace facemo
