#include "model/runtime.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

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
  if (!CudaAvailable()) {
    options.device = "cuda";
    EXPECT_THROW(ConfigureRuntime(options), std::invalid_argument);
  }
}

TEST(Runtime, ResolvesPrecision) {
  const torch::Device cpu(torch::kCPU), cuda(torch::kCUDA);
  EXPECT_EQ(ResolveMatmulPrecision("fp32", cpu), MatmulPrecision::kFloat32);
  EXPECT_EQ(ResolveMatmulPrecision("bf16", cpu), MatmulPrecision::kBFloat16);
  EXPECT_EQ(ResolveMatmulPrecision("auto", cpu),
            CpuHasNativeBFloat16() ? MatmulPrecision::kBFloat16 : MatmulPrecision::kFloat32);
  EXPECT_EQ(ResolveMatmulPrecision("auto", cuda), MatmulPrecision::kFloat32);
  RuntimeOptions options;
  options.precision = "half";
  EXPECT_THROW(ConfigureRuntime(options), std::invalid_argument);
  options.precision = "bf16";
  ConfigureRuntime(options);
  EXPECT_EQ(GetMatmulPrecision(), MatmulPrecision::kBFloat16);
  EXPECT_NE(DescribeRuntime().find("bf16 transformer matmuls"), std::string::npos);
  options.precision = "fp32";
  ConfigureRuntime(options);
  EXPECT_EQ(GetMatmulPrecision(), MatmulPrecision::kFloat32);
}

}  // namespace
}  // namespace wtmvs::model
