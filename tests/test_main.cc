// GoogleTest main for every colmap-wtmvs test: starts glog and fixes the
// random seeds before each test, as COLMAP's util/gtest_main.cc does, and
// removes the run's scratch folders when every test passed.
#include <cstdlib>
#include <cstring>

#include <glog/logging.h>
#include <gtest/gtest.h>

#include "tests/testing/testing.h"

namespace {

class SeedListener : public testing::EmptyTestEventListener {
  void OnTestStart(const testing::TestInfo&) override { std::srand(0); }
};

}  // namespace

int main(int argc, char** argv) {
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = 1;  // warnings and errors only
  testing::InitGoogleTest(&argc, argv);
  testing::UnitTest::GetInstance()->listeners().Append(new SeedListener);
  const int status = RUN_ALL_TESTS();
  // Scratch folders go once everything passed (kept after a failure, or
  // with WTMVS_KEEP_TEST_DIRS=1).
  const char* keep = std::getenv("WTMVS_KEEP_TEST_DIRS");
  if (status == 0 && !(keep != nullptr && std::strcmp(keep, "1") == 0)) wtmvs::testing::RemoveTestDirs();
  return status;
}
