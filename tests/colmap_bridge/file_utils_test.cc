#include "colmap_bridge/file_utils.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

TEST(WriteFileAtomically, FailureKeepsTheOldFileAndLeavesNoTemporary) {
  const std::string dir = testing::CreateTestDir();
  const std::string path = dir + "/out.txt";
  WriteFileAtomically(path, [](std::ostream& out) { out << "old"; });
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << "partial";
                                     throw std::runtime_error("crash while writing");
                                   }),
               std::runtime_error);
  std::ifstream file(path);
  std::string content((std::istreambuf_iterator<char>(file)), {});
  EXPECT_EQ(content, "old");
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) entries += e.exists();
  EXPECT_EQ(entries, 1);
}

TEST(WriteFileAtomically, CreatesParentFolders) {
  const std::string dir = testing::CreateTestDir();
  WriteFileAtomically(dir + "/a/b/c.bin", [](std::ostream& out) { out << "x"; });
  EXPECT_TRUE(FileExists(dir + "/a/b/c.bin"));
}

TEST(ReadFileBytes, MissingFileNamesThePath) {
  try {
    ReadFileBytes("/nonexistent/file.bin");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "/nonexistent/file.bin");
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos);
  }
}

// The published FNV-1a 64 test vectors; one changed byte changes the hash.
TEST(HashFileContents, IsFnv1aOfTheBytes) {
  const std::string dir = testing::CreateTestDir();
  WriteFileAtomically(dir + "/empty", [](std::ostream&) {});
  WriteFileAtomically(dir + "/a", [](std::ostream& out) { out << "a"; });
  WriteFileAtomically(dir + "/foobar", [](std::ostream& out) { out << "foobar"; });
  WriteFileAtomically(dir + "/foobaz", [](std::ostream& out) { out << "foobaz"; });
  EXPECT_EQ(HashFileContents(dir + "/empty"), 0xcbf29ce484222325ull);
  EXPECT_EQ(HashFileContents(dir + "/a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(HashFileContents(dir + "/foobar"), 0x85944171f73967e8ull);
  EXPECT_NE(HashFileContents(dir + "/foobaz"), HashFileContents(dir + "/foobar"));
  EXPECT_THROW(HashFileContents(dir + "/missing"), InputError);
}

TEST(Strings, TrimAndSplit) {
  EXPECT_EQ(Trim("  a b \t\r"), "a b");
  EXPECT_EQ(Trim("   "), "");
  EXPECT_EQ(Split("a,,b", ','), std::vector<std::string>({"a", "", "b"}));
  EXPECT_EQ(SplitWhitespace("  a \t b  c "), std::vector<std::string>({"a", "b", "c"}));
  EXPECT_EQ(JoinPaths("a/", "b"), "a/b");
  EXPECT_EQ(JoinPaths("a", "b"), "a/b");
}

// The test helper the test main calls after a run that passed: it removes
// the scratch folders (with what is in them) made in this process.
TEST(TestDirs, RemovedAfterTheRun) {
  const std::string a = testing::CreateTestDir(), b = testing::CreateTestDir();
  std::ofstream(a + "/file.txt") << "x";
  std::filesystem::create_directories(b + "/sub");
  EXPECT_GE(testing::RemoveTestDirs(), 2);
  EXPECT_FALSE(std::filesystem::exists(a));
  EXPECT_FALSE(std::filesystem::exists(b));
  EXPECT_EQ(testing::RemoveTestDirs(), 0);  // each folder once
}

}  // namespace
}  // namespace wtmvs::bridge
