// LibTorch's CUDA backend loaded on demand (model/runtime.h): a CPU run
// never maps libtorch_cuda.so; the first CudaAvailable() maps it, and ATen's
// CUDA hooks are then LibTorch's own (they know the CUDA runtime's version,
// which the stand-ins built into libtorch_cpu refuse to say), GPU or not.
// Its own binary, one test: ATen keeps its first answer about CUDA for the
// rest of the process.
#include <fstream>
#include <string>

#include <ATen/detail/CUDAHooksInterface.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model/runtime.h"

namespace wtmvs::model {
namespace {

bool LibraryMapped(const std::string& file_name) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    if (line.size() >= file_name.size() + 1 &&
        line.compare(line.size() - file_name.size() - 1, std::string::npos, "/" + file_name) == 0) {
      return true;
    }
  }
  return false;
}

TEST(CudaBackend, LoadedOnlyWhenACudaDeviceIsAsked) {
  if (!LoadsCudaOnDemand()) {
    GTEST_SKIP() << "this build links LibTorch's CUDA libraries at start (-DWTMVS_LINK_CUDA=ON), or its "
                    "LibTorch has none";
  }
  ASSERT_TRUE(LibraryMapped("libtorch_cpu.so"));  // the check itself reads the maps right
  RuntimeOptions options;
  options.num_threads = 1;
  EXPECT_TRUE(ConfigureRuntime(options).is_cpu());
  const torch::Tensor x = torch::ones({8, 8});
  EXPECT_FLOAT_EQ(torch::mm(x, x).sum().item<float>(), 512.f);
  EXPECT_NE(DescribeRuntime().find("CUDA not loaded"), std::string::npos) << DescribeRuntime();
  EXPECT_FALSE(LibraryMapped("libtorch_cuda.so"));
  EXPECT_TRUE(CudaBackendSource().empty());

  const bool available = CudaAvailable();
  EXPECT_TRUE(LibraryMapped("libtorch_cuda.so")) << CudaBackendSource();
  EXPECT_NE(CudaBackendSource().find("libtorch_cuda.so"), std::string::npos) << CudaBackendSource();
  long runtime_version = 0;
  EXPECT_NO_THROW(runtime_version = at::detail::getCUDAHooks().versionCUDART())
      << "ATen's CUDA hooks are still the CPU stand-ins";
  EXPECT_GT(runtime_version, 0);
  EXPECT_EQ(available, torch::cuda::is_available());
  EXPECT_EQ(DescribeRuntime().find("CUDA not loaded"), std::string::npos) << DescribeRuntime();
  // A CUDA device: available where LibTorch sees a GPU, a clear error elsewhere.
  options.device = "cuda";
  if (available) {
    EXPECT_TRUE(ConfigureRuntime(options).is_cuda());
  } else {
    EXPECT_THROW(ConfigureRuntime(options), std::invalid_argument);
  }
}

}  // namespace
}  // namespace wtmvs::model
