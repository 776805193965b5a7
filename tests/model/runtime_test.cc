#include "model/runtime.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/cuda.h>

namespace wtmvs::model {
namespace {

TEST(Runtime, SetsThreadsAndDevice) {
  RuntimeOptions options;
  options.num_threads = 1;
  EXPECT_TRUE(ConfigureRuntime(options).is_cpu());
  EXPECT_EQ(at::get_num_threads(), 1);
  options.num_threads = 2;
  ConfigureRuntime(options);
  EXPECT_EQ(at::get_num_threads(), 2);
  EXPECT_NE(DescribeRuntime().find("2 threads"), std::string::npos);
}

TEST(Runtime, RejectsUnknownOrMissingDevices) {
  RuntimeOptions options;
  options.device = "tpu";
  EXPECT_THROW(ConfigureRuntime(options), std::invalid_argument);
  if (!torch::cuda::is_available()) {
    options.device = "cuda";
    EXPECT_THROW(ConfigureRuntime(options), std::invalid_argument);
  }
}

}  // namespace
}  // namespace wtmvs::model
