#include "colmap_bridge/colmap_process.h"

#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

TEST(ColmapProcess, RunsAProgramWithItsOutputInTheLog) {
  const std::string dir = testing::CreateTestDir();
  const ColmapRun ok = RunColmap({"-c", "echo hello; exit 0"}, dir + "/ok.log", "/bin/sh");
  EXPECT_EQ(ok.exit_code, 0);
  std::ifstream log(dir + "/ok.log");
  std::string line;
  std::getline(log, line);
  EXPECT_EQ(line, "hello");
  EXPECT_EQ(RunColmap({"-c", "exit 3"}, dir + "/bad.log", "/bin/sh").exit_code, 3);
}

TEST(ColmapProcess, FailuresNameTheLogAndItsLastLines) {
  const std::string dir = testing::CreateTestDir();
  try {
    RunColmapOrThrow("mapper", {"-c", "echo 'No good initial image pair found'; exit 1"}, dir + "/m.log", "/bin/sh");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(dir + "/m.log"), std::string::npos) << what;
    EXPECT_NE(what.find("No good initial image pair"), std::string::npos) << what;
  }
}

TEST(ColmapProcess, FindsTheRealColmap) {
  if (testing::ColmapBinary().empty()) GTEST_SKIP() << "colmap is not installed";
  EXPECT_EQ(FindColmapBinary(), testing::ColmapBinary());
  EXPECT_EQ(RunColmap({"help"}, testing::CreateTestDir() + "/help.log").exit_code, 0);
}

}  // namespace
}  // namespace wtmvs::bridge
