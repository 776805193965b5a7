// GoogleTest main for every colmap-wtmvs test: starts glog and fixes the
// random seeds before each test, as COLMAP's util/gtest_main.cc does.
#include <cstdlib>

#include <glog/logging.h>
#include <gtest/gtest.h>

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
  return RUN_ALL_TESTS();
}
