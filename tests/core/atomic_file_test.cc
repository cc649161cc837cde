#include "core/atomic_file.h"

#include <fstream>

#include "core/error.h"
#include "core/output_folder.h"
#include "tests/support/testing.h"

namespace facemo {
namespace {

using facemo::testing::ScratchDir;

TEST(AtomicFile, ReplacesOnlyOnCommit) {
  ScratchDir scratch;
  const auto target = scratch / "out.txt";
  WriteTextFileAtomically(target, "old");
  {
    AtomicFile f(target);
    f.Write("new but unfinished");
    EXPECT_EQ(facemo::testing::ReadFileBytes(target), "old");  // not visible before commit
  }  // destroyed without Commit: as if the writer crashed mid-way
  EXPECT_EQ(facemo::testing::ReadFileBytes(target), "old");
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(scratch.path()))
    ++entries;
  EXPECT_EQ(entries, 1u);  // the temporary is gone
  AtomicFile g(target);
  g.Write("new");
  g.Commit();
  EXPECT_EQ(facemo::testing::ReadFileBytes(target), "new");
}

TEST(AtomicFile, FailedWriterLeavesTheOldFile) {
  ScratchDir scratch;
  const auto target = scratch / "out.bin";
  WriteTextFileAtomically(target, "kept");
  EXPECT_THROW(WriteAtomically(target,
                               [](const std::filesystem::path& temp) {
                                 std::ofstream(temp) << "partial";
                                 throw Error("encoder failed");
                               }),
               Error);
  EXPECT_EQ(facemo::testing::ReadFileBytes(target), "kept");
  EXPECT_THROW(AtomicFile(scratch / "no" / "such" / "dir" / "f"), Error);
}

TEST(OutputFolder, AppearsWholeOnCommitAndNeverOverwrites) {
  ScratchDir scratch;
  const auto out = scratch / "models";
  // A .partial left by a run that died goes; the new run builds its own.
  std::filesystem::create_directories(scratch / "models.partial");
  WriteTextFileAtomically(scratch / "models.partial" / "stale.json", "{}");
  {
    OutputFolder folder(out, "plots");
    EXPECT_FALSE(std::filesystem::exists(folder.partial() / "stale.json"));
    EXPECT_TRUE(std::filesystem::is_directory(folder.partial() / "plots"));
    WriteTextFileAtomically(folder.partial() / "coart.json", "{}");
    EXPECT_FALSE(std::filesystem::exists(out));  // nothing visible before the commit
    folder.Commit();
  }
  EXPECT_TRUE(std::filesystem::exists(out / "coart.json"));
  EXPECT_FALSE(std::filesystem::exists(scratch / "models.partial"));
  // A folder with something in it is never overwritten; one that fails goes without a trace.
  EXPECT_THROW(OutputFolder{out}, Error);
  {
    OutputFolder failed(scratch / "other");
    WriteTextFileAtomically(failed.partial() / "half.json", "{");
  }
  EXPECT_FALSE(std::filesystem::exists(scratch / "other"));
  EXPECT_FALSE(std::filesystem::exists(scratch / "other.partial"));
  // A path through a regular file names the folder and why.
  WriteTextFileAtomically(scratch / "file", "x");
  try {
    OutputFolder bad(scratch / "file" / "out");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("file/out: cannot create the output folder"), std::string::npos) << what;
    EXPECT_NE(what.find("Not a directory"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace facemo
