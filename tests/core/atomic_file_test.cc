#include "core/atomic_file.h"

#include <fstream>

#include "core/error.h"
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

}  // namespace
}  // namespace facemo
