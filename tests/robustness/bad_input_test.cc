// The bad-input matrix (issue #9, docs/robustness.md): every executable against a missing file,
// an empty file, a truncated file, the wrong format, a huge declared count, NaN values, an
// unwritable output and a full disk (a file-size limit). Each must exit 1 (2 for usage), never
// crash, name the file in its message, and leave no output behind. The matrix of messages is
// written to build/test-data/bad-input-matrix.md for the documentation.
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "core/c3d.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

namespace fs = std::filesystem;
using facemo::testing::ScratchDir;

const fs::path kTake = fs::path(FACEMO_SOURCE_DIR) / "fixtures/session/s026_neutral";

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

// Runs, checks the contract, records the first line of the message.
void Expect(const std::string& verb, const std::string& kase, const std::vector<std::string>& args,
            const std::string& must_name, const fs::path& output) {
  const auto r = facemo::testing::RunFacemo(verb, args);
  SCOPED_TRACE(verb + " / " + kase);
  EXPECT_TRUE(r.exit_code == 1 || r.exit_code == 2) << "exit " << r.exit_code << "\n" << r.err;
  EXPECT_NE(r.err.find(must_name), std::string::npos) << r.err;
  if (!output.empty()) {
    EXPECT_FALSE(fs::exists(output)) << output << " was left behind";
    EXPECT_FALSE(fs::exists(output.string() + ".partial")) << output << ".partial was left behind";
  }
  std::string first = r.err.substr(0, r.err.find('\n'));
  Matrix().push_back({"facemo-" + verb, kase, first, r.exit_code});
}

class BadInput : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    std::ostringstream md;
    md << "| executable | case | exit | message |\n|---|---|---|---|\n";
    for (const auto& r : Matrix()) {
      std::string m = r.message;
      for (auto& c : m)
        if (c == '|') c = '/';
      md << "| " << r.executable << " | " << r.kase << " | " << r.exit_code << " | " << m << " |\n";
    }
    const fs::path out = fs::path(FACEMO_BIN_DIR).parent_path() / "test-data/bad-input-matrix.md";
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
}  // namespace facemo
