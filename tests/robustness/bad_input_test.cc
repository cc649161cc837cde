// The bad-input matrix (docs/robustness.md): every executable against a missing file,
// an empty file, a truncated file, the wrong format, a huge declared count, NaN and infinite
// values, mismatched frame rates, an unwritable output and a full disk (a file-size limit). Each
// must exit 1 (2 for usage), never crash, name the file in its message, and leave no output
// behind. The one deliberate exception: non-finite samples inside marker or audio data are read
// as gaps or silence (exit 0, a warning naming the file), so one bad sample never costs a take;
// non-finite values anywhere else (times, models, rates) are errors. The matrix of messages is
// written to build/test-data/bad-input-matrix/ for the documentation.
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/c3d.h"
#include "core/json_io.h"
#include "core/subprocess.h"
#include "core/take.h"
#include "core/trc.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

namespace fs = std::filesystem;
using facemo::testing::ScratchDir;

const fs::path kTake = fs::path(FACEMO_SOURCE_DIR) / "fixtures/session/s026_neutral";
// Every executable a user runs (build/bin/facemo-VERB).
const std::vector<std::string> kUserVerbs = {
    "info", "sync",   "clean", "normalize", "align",   "pairs", "learn",   "synth",
    "eval", "import", "rig",   "capture",   "fixture", "face",  "retarget"};

std::string Bytes(const fs::path& p) { return facemo::testing::ReadFileBytes(p); }
void Write(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << bytes;
}

// A take folder whose take.c3d is replaced by `c3d` (take.json then lists a checksum it fails:
// read without checksum verification where the executable allows, else the checksum error).
fs::path BadTake(const fs::path& dir, const std::string& name, const std::string& c3d) {
  const fs::path t = dir / name;
  fs::create_directories(t);
  for (const auto& e : fs::directory_iterator(kTake))
    if (e.is_regular_file()) fs::copy_file(e.path(), t / e.path().filename());
  Write(t / "take.c3d", c3d);
  return t;
}

struct Case {
  std::string name;
  std::string input;  // path given to the executable
};

struct Row {
  std::string executable, kase, message;
  int exit_code;
};

std::vector<Row>& Matrix() {
  static std::vector<Row> rows;
  return rows;
}

// The message as the matrix shows it: the first line, and the innermost "caused by:" line (the
// field and what was expected) when there is a chain.
std::string Summary(const std::string& err) {
  const size_t error = err.find("error: ");  // the error line, after any warnings or results
  const size_t begin = error == std::string::npos ? 0 : err.rfind('\n', error) + 1;
  std::string first = err.substr(begin, err.find('\n', begin) - begin);
  const size_t cause = err.rfind("caused by: ");
  if (cause != std::string::npos) {
    const size_t from = cause + 11;
    first += " — " + err.substr(from, err.find('\n', from) - from);
  }
  return first;
}

// Runs, checks the contract, records the message.
void Expect(const std::string& verb, const std::string& kase, const std::vector<std::string>& args,
            const std::string& must_name, const fs::path& output) {
  const auto r = facemo::testing::RunFacemo(verb, args);
  SCOPED_TRACE(verb + " / " + kase);
  // A bad file is never a usage error (docs/CONVENTIONS.md, "Exit codes").
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(r.err.find("Run with --help"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(must_name), std::string::npos) << r.err;
  if (!output.empty()) {
    EXPECT_FALSE(fs::exists(output)) << output << " was left behind";
    EXPECT_FALSE(fs::exists(output.string() + ".partial")) << output << ".partial was left behind";
  }
  Matrix().push_back({"facemo-" + verb, kase, Summary(r.err), r.exit_code});
}

// For the non-finite samples read as gaps: exit 0, a warning naming the file and `what`.
facemo::testing::CommandResult ExpectWarned(const std::string& verb, const std::string& kase,
                                            const std::vector<std::string>& args,
                                            const std::string& must_name, const std::string& what) {
  auto r = facemo::testing::RunFacemo(verb, args);
  SCOPED_TRACE(verb + " / " + kase);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const size_t w = r.err.find("warning: ");
  EXPECT_NE(w, std::string::npos) << r.err;
  const std::string line = w == std::string::npos ? "" : r.err.substr(w, r.err.find('\n', w) - w);
  EXPECT_NE(line.find(must_name), std::string::npos) << r.err;
  EXPECT_NE(line.find(what), std::string::npos) << r.err;
  Matrix().push_back({"facemo-" + verb, kase, line, r.exit_code});
  return r;
}

class BadInput : public ::testing::Test {
 protected:
  // Each test writes its rows to build/test-data/bad-input-matrix/TEST.md (ctest runs every test
  // in its own process); docs/robustness.md joins them in the order of this file.
  void SetUp() override { Matrix().clear(); }
  void TearDown() override {
    std::ostringstream md;
    for (const auto& r : Matrix()) {
      std::string m = r.message;
      for (auto& c : m)
        if (c == '|') c = '/';
      md << "| " << r.executable << " | " << r.kase << " | " << r.exit_code << " | " << m << " |\n";
    }
    const fs::path out =
        fs::path(FACEMO_BIN_DIR).parent_path() / "test-data/bad-input-matrix" /
        (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".md");
    fs::create_directories(out.parent_path());
    std::ofstream(out) << md.str();
  }
  ScratchDir dir_;
};

TEST_F(BadInput, TakeReadersAndTheirExecutables) {
  const std::string good = Bytes(kTake / "take.c3d");
  ASSERT_GT(good.size(), 2000u);
  std::string huge = good;
  // C3D point count (header word 2, 16-bit) and the frame range (words 4-5) at their maximum.
  huge[2] = '\xff', huge[3] = '\x7f';
  huge[6] = '\x01', huge[7] = '\x00', huge[8] = '\xff', huge[9] = '\xff';
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"empty file", ""},
      {"truncated file", good.substr(0, good.size() / 3)},
      {"wrong format", "\x89PNG\r\n\x1a\n not a C3D at all"},
      {"huge declared counts", huge}};
  for (const auto& [kase, bytes] : bad) {
    const fs::path t = BadTake(dir_.path(), "t" + std::to_string(&kase - &bad[0].first), bytes);
    Expect("info", kase, {(t / "take.c3d").string()}, "take.c3d", {});
    Expect("clean", kase, {t.string(), "-o", (dir_ / "out").string()}, "take.c3d", dir_ / "out");
    Expect("normalize", kase, {t.string(), "-o", (dir_ / "out").string()}, "take.c3d",
           dir_ / "out");
    fs::remove_all(t);
  }
  // Missing input.
  Expect("info", "missing file", {(dir_ / "nope.c3d").string()}, "nope.c3d", {});
  Expect("clean", "missing file", {(dir_ / "nope").string(), "-o", (dir_ / "out").string()}, "nope",
         dir_ / "out");
  Expect("normalize", "missing file", {(dir_ / "nope").string(), "-o", (dir_ / "out").string()},
         "nope", dir_ / "out");
  Expect("import", "missing file", {(dir_ / "nope.ema").string(), "-o", (dir_ / "out").string()},
         "nope.ema", dir_ / "out");
  // An unwritable output (a path through a regular file: even root cannot create it).
  Write(dir_ / "file", "x");
  Expect("clean", "unwritable output", {kTake.string(), "-o", (dir_ / "file/out").string()},
         "file/out", {});
  Expect("normalize", "unwritable output", {kTake.string(), "-o", (dir_ / "file/out").string()},
         "file/out", {});
}

TEST_F(BadInput, MediaLabelsAndModels) {
  Write(dir_ / "empty.wav", "");
  Write(dir_ / "text.wav", "RIFF but not a wave file");
  Expect("sync", "empty file",
         {(dir_ / "empty.wav").string(), (kTake / "take.wav").string(), "-o",
          (dir_ / "s.json").string()},
         "empty.wav", dir_ / "s.json");
  Expect("sync", "wrong format",
         {(dir_ / "text.wav").string(), (kTake / "take.wav").string(), "-o",
          (dir_ / "s.json").string()},
         "text.wav", dir_ / "s.json");
  Expect("sync", "missing file",
         {(dir_ / "nope.wav").string(), (kTake / "take.wav").string(), "-o",
          (dir_ / "s.json").string()},
         "nope.wav", dir_ / "s.json");
  Expect("align", "wrong format",
         {(dir_ / "text.wav").string(), "--text", "two blue fish", "-o", (dir_ / "al").string()},
         "text.wav", dir_ / "al.TextGrid");
  // Synthesis from bad models and labels.
  Write(dir_ / "coart.json", "{\"format\": \"facemo-coart-model\", \"version\": 1, \"pca\": 3}");
  Write(dir_ / "vis.json", "");
  Write(dir_ / "phones.lab", "0 0.1 sil\n0.1 nan AA\n");
  Write(dir_ / "good.lab", "0 0.1 sil\n0.1 0.2 AA\n0.2 0.3 sil\n");
  Expect("synth", "wrong format",
         {"--phones", (dir_ / "good.lab").string(), "--coart", (dir_ / "coart.json").string(),
          "--visemes", (dir_ / "vis.json").string(), "-o", (dir_ / "syn").string()},
         "coart.json", dir_ / "syn");
  Expect("synth", "NaN values",
         {"--phones", (dir_ / "phones.lab").string(), "--coart", (dir_ / "coart.json").string(),
          "--visemes", (dir_ / "vis.json").string(), "-o", (dir_ / "syn").string()},
         "phones.lab", dir_ / "syn");
  Expect("learn", "missing file", {"coart", (dir_ / "nope").string(), "-o", (dir_ / "m").string()},
         "nope", dir_ / "m");
  Write(dir_ / "empty.mks", "");
  Write(dir_ / "bad.mks", "MKS1\x01\x00\x00\x00garbage garbage garbage");
  Expect("capture", "empty file",
         {"--source", "replay:" + (dir_ / "empty.mks").string(), "--session",
          (dir_ / "sess").string(), "--take", "t"},
         "empty.mks", dir_ / "sess/t");
  Expect("capture", "wrong format",
         {"--source", "replay:" + (dir_ / "bad.mks").string(), "--session",
          (dir_ / "sess").string(), "--take", "t2"},
         "bad.mks", dir_ / "sess/t2");
  Expect("eval", "missing file",
         {"--train", (dir_ / "nope").string(), "--test", kTake.string(), "--markers", "UL", "-o",
          (dir_ / "ev").string()},
         "nope", dir_ / "ev/summary.json");
}

// A copy of the bundled take (with its truth/ folder) whose take.json `edit` changes.
fs::path EditedTake(const fs::path& dir, const std::string& name,
                    const std::function<void(nlohmann::json&)>& edit) {
  const fs::path t = dir / name;
  fs::copy(kTake, t, fs::copy_options::recursive);
  nlohmann::json j = ReadJsonFile(t / "take.json");
  edit(j);
  std::ofstream(t / "take.json") << j.dump(1);
  return t;
}

TEST_F(BadInput, NonFiniteValues) {
  // Marker data: three measured samples made NaN, +inf and -inf in a float C3D (written by the
  // take writer, so the checksums hold). They are read as gaps (and filled), with a warning.
  Take take = ReadTakeFolder(kTake);
  take.video.reset();
  take.attachments.clear();
  take.manifest.files.clear();
  const float bad_values[] = {NAN, INFINITY, -INFINITY};
  std::vector<std::pair<int64_t, int>> spoiled;
  for (int64_t f = 10; spoiled.size() < 3; f += 20) {
    const size_t i = take.markers.sample_index(f, 3);
    ASSERT_TRUE(SampleHasPosition(take.markers.flags[i]));
    take.markers.positions_mm[3 * i + spoiled.size() % 3] = bad_values[spoiled.size()];
    spoiled.emplace_back(f, 3);
  }
  WriteTakeFolder(dir_ / "nan", take);
  ExpectWarned("clean", "NaN and infinite marker values",
               {(dir_ / "nan").string(), "-o", (dir_ / "nan_clean").string()}, "take.c3d",
               "non-finite");
  const Take cleaned = ReadTakeFolder(dir_ / "nan_clean");
  for (size_t i = 0; i < cleaned.markers.flags.size(); ++i) {
    if (!SampleHasPosition(cleaned.markers.flags[i])) continue;
    for (int c = 0; c < 3; ++c) ASSERT_TRUE(std::isfinite(cleaned.markers.positions_mm[3 * i + c]));
  }
  for (const auto& [f, m] : spoiled) {
    const uint8_t fl = cleaned.markers.flags[cleaned.markers.sample_index(f, m)];
    EXPECT_TRUE(fl & (kSampleFilled | kSampleInterpolated))
        << "frame " << f << " flags " << int(fl);
  }
  ExpectWarned("normalize", "NaN and infinite marker values",
               {(dir_ / "nan").string(), "-o", (dir_ / "nan_norm").string()}, "take.c3d",
               "non-finite");

  // TRC: "NaN" is how some writers mark a marker not seen; it is a gap.
  WriteTrc(dir_ / "m.trc", take.markers);
  std::string trc = Bytes(dir_ / "m.trc");
  size_t row = 0;
  for (int line = 0; line < 5; ++line) row = trc.find('\n', row) + 1;
  while (trc[row] == '\n' || trc[row] == '\r') ++row;  // the first data row: Frame#, Time, X1...
  const size_t x1 = trc.find('\t', trc.find('\t', row) + 1) + 1;
  trc.replace(x1, trc.find('\t', x1) - x1, "NaN");
  Write(dir_ / "m.trc", trc);
  auto r = facemo::testing::RunFacemo(
      "import", {(dir_ / "m.trc").string(), "-o", (dir_ / "m_take").string(), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Take imported = ReadTakeFolder(dir_ / "m_take");
  EXPECT_FALSE(SampleHasPosition(imported.markers.flags[imported.markers.sample_index(0, 0)]));
  EXPECT_TRUE(SampleHasPosition(imported.markers.flags[imported.markers.sample_index(0, 1)]));
  Matrix().push_back({"facemo-import", "NaN marker values (TRC)",
                      "(none: a NaN field is a marker not seen, read as a gap)", 0});

  // Audio: the take's sound as 32-bit float with a burst of NaN and an infinite sample. Read as
  // silence with a warning; the sync against the original still finds offset 0.
  Audio audio = *take.audio;
  audio.encoding = SampleEncoding::kFloat32;
  audio.bext.reset();  // else the two files' BWF timecodes give the offset without any decoding
  for (size_t i = 24000; i < 24480; ++i) audio.samples[i] = NAN;
  audio.samples[30000] = INFINITY;
  WriteWav(dir_ / "nan.wav", audio);
  ExpectWarned("sync", "NaN and infinite audio samples",
               {(kTake / "take.wav").string(), (dir_ / "nan.wav").string(), "-o",
                (dir_ / "s.json").string(), "-q"},
               "nan.wav", "non-finite");
  const auto sync = ReadJsonFile(dir_ / "s.json");
  EXPECT_NEAR(sync.at("offset_s").get<double>(), 0.0, 1.0 / 48000);

  // A video whose timecode tag is not a timecode: said and ignored, the sound still syncs.
  RunProcessChecked({"ffmpeg",
                     "-hide_banner",
                     "-loglevel",
                     "error",
                     "-nostdin",
                     "-y",
                     "-f",
                     "lavfi",
                     "-i",
                     "color=size=64x48:rate=25",
                     "-i",
                     (kTake / "take.wav").string(),
                     "-shortest",
                     "-c:v",
                     "mpeg4",
                     "-c:a",
                     "pcm_s16le",
                     "-metadata",
                     "timecode=noon",
                     (dir_ / "tc.mkv").string()});
  ExpectWarned("sync", "a timecode tag that is not a timecode",
               {(kTake / "take.wav").string(), (dir_ / "tc.mkv").string(), "-o",
                (dir_ / "s2.json").string(), "-q"},
               "tc.mkv", "timecode \"noon\"");
  const auto sync2 = ReadJsonFile(dir_ / "s2.json");
  EXPECT_EQ(sync2.at("method"), "gcc-phat");
  EXPECT_NEAR(sync2.at("offset_s").get<double>(), 0.0, 1.0 / 48000);

  // Non-finite values where no gap can stand for them: errors.
  Write(dir_ / "inf.lab", "0 0.1 sil\n0.1 inf AA\n");
  Write(dir_ / "coart.json", "{\"format\": \"facemo-coart-model\", \"version\": 1, \"pca\": 3}");
  Write(dir_ / "vis.json", "");
  Expect("synth", "infinite values (labels)",
         {"--phones", (dir_ / "inf.lab").string(), "--coart", (dir_ / "coart.json").string(),
          "--visemes", (dir_ / "vis.json").string(), "-o", (dir_ / "syn").string()},
         "inf.lab", dir_ / "syn");
  Write(dir_ / "huge.json", "{\"format\": \"facemo-coart-model\", \"version\": 1, \"pca\": 1e999}");
  Write(dir_ / "good.lab", "0 0.1 sil\n0.1 0.2 AA\n0.2 0.3 sil\n");
  Expect("synth", "infinite values (model)",
         {"--phones", (dir_ / "good.lab").string(), "--coart", (dir_ / "huge.json").string(),
          "--visemes", (dir_ / "vis.json").string(), "-o", (dir_ / "syn").string()},
         "huge.json", dir_ / "syn");
  const fs::path nan_rate =
      EditedTake(dir_.path(), "nan_rate", [](nlohmann::json& j) { j["frame_rate_hz"] = -1.0; });
  Expect("clean", "NaN / negative rate", {nan_rate.string(), "-o", (dir_ / "o").string()},
         "frame_rate_hz", dir_ / "o");
}

TEST_F(BadInput, MismatchedFrameRates) {
  // take.json says 100 Hz, take.c3d holds 120 Hz.
  const fs::path t =
      EditedTake(dir_.path(), "rate", [](nlohmann::json& j) { j["frame_rate_hz"] = 100.0; });
  for (const std::string verb : {"clean", "normalize"}) {
    Expect(verb, "mismatched frame rates", {t.string(), "-o", (dir_ / "out").string()},
           "frame_rate_hz", dir_ / "out");
  }
  Expect("info", "mismatched frame rates", {t.string()}, "frame_rate_hz", {});
  Expect("align", "mismatched frame rates", {"--take", t.string(), "-o", (dir_ / "al").string()},
         "frame_rate_hz", dir_ / "al");
  Expect("pairs", "mismatched frame rates",
         {t.string(), "-o", (dir_ / "pairs").string(), "--blendshapes", "jawOpen"}, "frame_rate_hz",
         dir_ / "pairs");
  Expect("eval", "mismatched frame rates",
         {"--train", t.string(), "--test", kTake.string(), "--markers", "UL", "-o",
          (dir_ / "ev").string()},
         "frame_rate_hz", dir_ / "ev/summary.json");
  // A C3D whose analog rate is not a whole multiple of its point rate cannot be a take.
}

TEST_F(BadInput, TheOtherExecutables) {
  Write(dir_ / "empty.c3d", "");
  Write(dir_ / "text.glb", "glTF? no, plain text");
  Write(dir_ / "file", "x");
  // facemo-import.
  Expect("import", "empty file", {(dir_ / "empty.c3d").string(), "-o", (dir_ / "imp").string()},
         "empty.c3d", dir_ / "imp");
  Write(dir_ / "short.trc", "PathFileType\t4\t(X/Y/Z)\tshort.trc\n");
  Expect("import", "truncated file", {(dir_ / "short.trc").string(), "-o", (dir_ / "imp").string()},
         "short.trc", dir_ / "imp");
  Write(dir_ / "huge.trc",
        "PathFileType\t4\t(X/Y/Z)\thuge.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\t"
        "OrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n120\t120\t999999999999\t99999999\tmm\t"
        "120\t1\t999999999999\nFrame#\tTime\tA\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n");
  Expect("import", "huge declared counts",
         {(dir_ / "huge.trc").string(), "-o", (dir_ / "imp").string()}, "huge.trc", dir_ / "imp");
  Expect("import", "unwritable output",
         {(kTake / "take.c3d").string(), "-o", (dir_ / "file/imp").string()}, "file/imp", {});
  // facemo-retarget: a take that is not normalized, a head that is not a glTF, a calibration that
  // is not one.
  Write(dir_ / "cal.json", "{\"format\": \"facemo-calibration\", \"version\": 1}");
  Expect("retarget", "take not normalized",
         {kTake.string(), "--face", (dir_ / "text.glb").string(), "-o", (dir_ / "rt").string()},
         "no normalize record", dir_ / "rt");
  Expect("retarget", "missing file",
         {(dir_ / "nope").string(), "--face", (dir_ / "text.glb").string(), "-o",
          (dir_ / "rt").string()},
         "nope", dir_ / "rt");
  // facemo-align.
  Expect("align", "missing file",
         {(dir_ / "nope.wav").string(), "--text", "two", "-o", (dir_ / "al").string()}, "nope.wav",
         dir_ / "al.TextGrid");
  Write(dir_ / "empty.wav", "");
  Expect("align", "empty file",
         {(dir_ / "empty.wav").string(), "--text", "two", "-o", (dir_ / "al").string()},
         "empty.wav", dir_ / "al.TextGrid");
  Expect("align", "unwritable output",
         {(kTake / "take.wav").string(), "--text", "two", "-o", (dir_ / "file/al").string()},
         "file", {});
  // facemo-pairs.
  Expect("pairs", "missing file",
         {(dir_ / "nope").string(), "-o", (dir_ / "pairs").string(), "--blendshapes", "jawOpen"},
         "nope", dir_ / "pairs");
  Expect("pairs", "wrong format",
         {kTake.string(), "-o", (dir_ / "pairs").string(), "--face", (dir_ / "text.glb").string()},
         "text.glb", dir_ / "pairs");
  Expect("pairs", "unwritable output",
         {kTake.string(), "-o", (dir_ / "file/pairs").string(), "--blendshapes", "jawOpen"},
         "file/pairs", {});
  // facemo-learn: each model from a folder that is not what it needs.
  fs::create_directories(dir_ / "nothing");
  for (const std::string model : {"coart", "expr", "visemes"}) {
    Expect("learn", "missing file", {model, (dir_ / "nope").string(), "-o", (dir_ / "m").string()},
           "nope", dir_ / "m");
    Expect("learn", "empty folder",
           {model, (dir_ / "nothing").string(), "-o", (dir_ / "m").string()}, "nothing",
           dir_ / "m");
  }
  fs::create_directories(dir_ / "pairs_nocsv");
  Write(dir_ / "pairs_nocsv/pairs.json", "{\"format\": \"facemo-pairs\", \"version\": 1}");
  Expect("learn", "wrong format",
         {"rbf", (dir_ / "pairs_nocsv").string(), "-o", (dir_ / "m").string()}, "pairs.json",
         dir_ / "m");
  // facemo-rig: a session it cannot serve.
  Expect("rig", "missing file", {"--session", (dir_ / "nope").string(), "--once"}, "nope", {});
  Expect("rig", "empty folder", {"--session", (dir_ / "nothing").string(), "--once"}, "nothing",
         {});
  // facemo-fixture.
  Expect("fixture", "unwritable output",
         {"-o", (dir_ / "file/session").string(), "--sentences", "1", "--no-video"}, "file/session",
         {});
  Expect("fixture", "unwritable output (face)",
         {"--default-face", (dir_ / "file/face.glb").string()}, "file/face.glb", {});
  // facemo-face place: heads it cannot mark (the face is read before the key visemes).
  auto place = [&](const fs::path& face) {
    std::vector<std::string> a = {"place",
                                  "--face",
                                  face.string(),
                                  "--visemes",
                                  (dir_ / "vis.json").string(),
                                  "-o",
                                  (dir_ / "mv.json").string()};
    for (const char* l : {"NOSE_TIP=1", "CHIN=2", "LCL=3", "LCR=4"})
      a.push_back(std::string("--landmark=") + l);
    return a;
  };
  Expect("face", "missing file", place(dir_ / "nope.glb"), "nope.glb", dir_ / "mv.json");
  Expect("face", "wrong format", place(dir_ / "text.glb"), "text.glb", dir_ / "mv.json");
  Write(dir_ / "plain.gltf", R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}]})");
  Expect("face", "no morph targets", place(dir_ / "plain.gltf"), "plain.gltf", dir_ / "mv.json");
  // facemo-face render: weights it cannot read (the weights are read before the face).
  auto render = [&](const fs::path& weights) {
    return std::vector<std::string>{
        "render",         "--face", (dir_ / "nope.glb").string(), "--weights",
        weights.string(), "-o",     (dir_ / "frames").string()};
  };
  Expect("face", "missing file (render)", render(dir_ / "nope.csv"), "nope.csv",
         dir_ / "frames/closure.png");
  Write(dir_ / "w_header.csv", "frame,jawOpen\n0,0.5\n");
  Expect("face", "wrong format (render)", render(dir_ / "w_header.csv"), "w_header.csv: line 1",
         dir_ / "frames/closure.png");
  Write(dir_ / "w_short.csv", "time_s,jawOpen,mouthSmile\n0.0,0.1,0.2\n0.1,0.3\n");
  Expect("face", "truncated file (render)", render(dir_ / "w_short.csv"), "w_short.csv: line 3",
         dir_ / "frames/closure.png");
  Write(dir_ / "w_nan.csv", "time_s,jawOpen\n0.0,0.1\n0.1,nan\n");
  Expect("face", "non-finite value (render)", render(dir_ / "w_nan.csv"), "line 3 jawOpen",
         dir_ / "frames/closure.png");
  Write(dir_ / "w_back.csv", "time_s,jawOpen\n0.2,0.1\n0.1,0.1\n");
  Expect("face", "times out of order (render)", render(dir_ / "w_back.csv"), "line 3 time_s",
         dir_ / "frames/closure.png");
  Write(dir_ / "w_nojaw.csv", "time_s,browInnerUp\n0.0,0.1\n0.1,0.1\n");
  Expect("face", "no jawOpen (render)", render(dir_ / "w_nojaw.csv"), "jawOpen",
         dir_ / "frames/closure.png");
  // facemo-info on files of every kind it reads.
  Expect("info", "wrong format", {(dir_ / "text.glb").string()}, "text.glb", {});
  Write(dir_ / "bad.json", "{\"format\": \"facemo-coart-model\", \"version\": 1, \"pca\": [1, 2");
  Expect("info", "truncated file (JSON)", {(dir_ / "bad.json").string()}, "bad.json", {});
  // facemo-eval: a train take that is not a take.
  Expect("eval", "empty folder",
         {"--train", (dir_ / "nothing").string(), "--test", kTake.string(), "--markers", "UL", "-o",
          (dir_ / "ev").string()},
         "nothing", dir_ / "ev/summary.json");
}

// A full disk: the output cannot be written (a file-size limit); no half file remains.
TEST_F(BadInput, FullDiskLeavesNoHalfWrittenOutput) {
  const std::string bin = FACEMO_BIN_DIR;
  const fs::path out = dir_ / "out";
  const std::string cmd = "ulimit -f 50 && exec '" + bin + "/facemo-clean' '" + kTake.string() +
                          "' -o '" + out.string() + "' 2>'" + (dir_ / "err").string() + "'";
  const int status = std::system(("sh -c \"" + cmd + "\"").c_str());
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal";
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = Bytes(dir_ / "err");
  EXPECT_NE(err.find("out"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out / "take.json")) << "an incomplete take was left under its name";
  Matrix().push_back(
      {"facemo-clean", "full disk", err.substr(0, err.find('\n')), WEXITSTATUS(status)});
}

}  // namespace
// docs/CONVENTIONS.md, "Exit codes": 2 only for a command line the tool cannot act on, with the
// help trailer; 1 for everything else, never with the trailer; an output that exists is refused
// before any work (the folder is left as it was and nothing is printed on stdout).
TEST_F(BadInput, ExitCodePolicy) {
  for (const auto& verb : kUserVerbs) {
    const auto r = facemo::testing::RunFacemo(verb, {"--no-such-flag"});
    EXPECT_EQ(r.exit_code, 2) << verb << ": " << r.err;
    EXPECT_NE(r.err.find("Run with --help"), std::string::npos) << verb << ": " << r.err;
  }
  const fs::path take = dir_ / "take", full = dir_ / "full";
  fs::create_directories(take);
  for (const auto& e : fs::directory_iterator(kTake))
    if (e.is_regular_file()) fs::copy_file(e.path(), take / e.path().filename());
  Write(full / "keep.txt", "mine");
  const std::string wav = (take / "take.wav").string();
  const struct {
    std::string verb;
    std::vector<std::string> args;
  } exists[] = {
      {"clean", {take.string(), "-o", take.string()}},
      {"normalize", {take.string(), "-o", take.string()}},
      {"align", {"--take", take.string(), "-o", take.string()}},
      {"pairs", {take.string(), "-o", full.string()}},
      {"learn", {"coart", dir_.path().string(), "-o", full.string()}},
      {"synth", {"--coart", "c.json", "--visemes", "v.json", "--text", "hi", "-o", full.string()}},
      {"retarget", {take.string(), "--face", "head.glb", "-o", full.string()}},
      {"eval", {"--performer", "10", "-o", full.string()}},
      {"import", {(take / "take.c3d").string(), "-o", take.string()}},
      {"fixture", {"--out", take.string(), "--sentences", "1"}},
      {"capture",
       {"--source", "replay:" + kTake.string(), "--session", dir_.path().string(), "--take",
        "take"}},
  };
  for (const auto& c : exists) {
    const auto r = facemo::testing::RunFacemo(c.verb, c.args);
    EXPECT_EQ(r.exit_code, 1) << c.verb << ": " << r.err;
    EXPECT_EQ(r.err.find("Run with --help"), std::string::npos) << c.verb << ": " << r.err;
    EXPECT_NE(r.err.find("overwritten"), std::string::npos) << c.verb << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << c.verb << " worked before refusing: " << r.out;
    Matrix().push_back({"facemo-" + c.verb, "output exists", Summary(r.err), r.exit_code});
  }
  EXPECT_EQ(Bytes(full / "keep.txt"), "mine");
  EXPECT_EQ(Bytes(take / "take.c3d"), Bytes(kTake / "take.c3d"));
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(take)) left.push_back(e.path().filename().string());
  std::vector<std::string> shipped;
  for (const auto& e : fs::directory_iterator(kTake))
    if (e.is_regular_file()) shipped.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  std::sort(shipped.begin(), shipped.end());
  EXPECT_EQ(left, shipped) << "a refused command wrote into the take";
  // Words the aligner cannot pronounce come from the text, not the command line: exit 1.
  const auto digits =
      facemo::testing::RunFacemo("align", {wav, "--text", "room 101", "-o", (dir_ / "a").string()});
  EXPECT_EQ(digits.exit_code, 1) << digits.err;
  EXPECT_EQ(digits.err.find("Run with --help"), std::string::npos) << digits.err;
  const auto empty =
      facemo::testing::RunFacemo("align", {wav, "--text", " ", "-o", (dir_ / "a").string()});
  EXPECT_EQ(empty.exit_code, 2) << empty.err;
  EXPECT_NE(empty.err.find("--text: expected words"), std::string::npos) << empty.err;
}

// What --help shows: choices of every option that has a fixed set, plain --no-X flags, no path
// of this build, and the common options under a subcommand.
TEST(Help, ShowsChoicesPlainFlagsAndTheCommonOptions) {
  for (const auto& verb : kUserVerbs) {
    const auto r = facemo::testing::RunFacemo(verb, {"--help"});
    EXPECT_EQ(r.exit_code, 0) << verb;
    EXPECT_EQ(r.out.find("{false}"), std::string::npos) << verb << ":\n" << r.out;
    EXPECT_EQ(r.out.find(FACEMO_SOURCE_DIR), std::string::npos) << verb << ":\n" << r.out;
  }
  auto help = [](const std::string& verb, std::vector<std::string> args = {}) {
    args.push_back("--help");
    return facemo::testing::RunFacemo(verb, args).out;
  };
  EXPECT_NE(help("rig").find("--pace TEXT:{realtime,fast}"), std::string::npos) << help("rig");
  EXPECT_NE(help("rig").find("{mks1,qtm}"), std::string::npos);
  EXPECT_NE(help("capture").find("{realtime,fast}"), std::string::npos);
  EXPECT_NE(help("eval").find("{skip,mean,pause}"), std::string::npos);
  EXPECT_NE(help("synth").find("{file,deng2006,trajectory,window,fusion}"), std::string::npos);
  EXPECT_NE(help("synth").find("{arpabet,festival,timit,sampa,mocha}"), std::string::npos);
  EXPECT_NE(help("align").find("{auto,textgrid,lab,htk,segs,json}"), std::string::npos);
  for (const char* sub : {"coart", "expr", "visemes", "rbf"}) {
    const std::string h = help("learn", {sub});
    EXPECT_NE(h.find("--progress"), std::string::npos) << sub << ":\n" << h;
  }
  EXPECT_NE(help("learn", {"coart"}).find("{auto,deng2006,trajectory,window,fusion}"),
            std::string::npos);
  // List options take commas as well as spaces, with the same result.
  ScratchDir dir;
  const auto spaces = facemo::testing::RunFacemo(
      "normalize", {kTake.string(), "--rigid", "NOSE_TIP", "NOSE_BRIDGE", "EYE_IN_L", "EYE_IN_R",
                    "-o", (dir / "spaces").string()});
  ASSERT_EQ(spaces.exit_code, 0) << spaces.err;
  const auto commas = facemo::testing::RunFacemo(
      "normalize", {kTake.string(), "--rigid", "NOSE_TIP,NOSE_BRIDGE,EYE_IN_L,EYE_IN_R", "-o",
                    (dir / "commas").string()});
  ASSERT_EQ(commas.exit_code, 0) << commas.err;
  EXPECT_EQ(Bytes(dir / "spaces/head_pose.csv"), Bytes(dir / "commas/head_pose.csv"));
  // And the choices are enforced as usage errors.
  const auto bad = facemo::testing::RunFacemo("rig", {"--pace", "slow", "x"});
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--pace"), std::string::npos) << bad.err;
}

// A new user's first steps with a C3D of their own (issue "first hour", points 8 and 10): the
// import says its rate as a person writes it, facemo-info shows "-" for what the take lacks, and
// facemo-align --take says when it replaces the take's own labels.
TEST(FirstHour, ImportInfoAndAlignSayWhatTheyDid) {
  ScratchDir dir;
  const fs::path src = fs::path(FACEMO_SOURCE_DIR) / "fixtures/session/s026_happy";
  auto r = facemo::testing::RunFacemo(
      "import", {(src / "take.c3d").string(), "--audio", (src / "take.wav").string(), "--phones",
                 (src / "truth/phones.lab").string(), "--sentence",
                 "Two blue fish swam in the tank.", "-o", (dir / "mine").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("at 120 Hz"), std::string::npos) << r.err;
  r = facemo::testing::RunFacemo("info", {(dir / "mine").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("subject -  expression neutral"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("timecode -"), std::string::npos) << r.out;
  r = facemo::testing::RunFacemo(
      "align", {"--take", (dir / "mine").string(), "-o", (dir / "aligned").string(),
                "--corrections", "festival"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("its own phones (phones.lab, e.g. an import's reference labels) are "
                       "replaced by the alignment's"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(Bytes(dir / "mine/phones.lab"), Bytes(src / "truth/phones.lab"))
      << "the source take keeps its labels";
}

}  // namespace facemo
