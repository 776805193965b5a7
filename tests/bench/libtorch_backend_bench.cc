// Times the LibTorch operations WT-MVSNet is made of, to choose between
// LibTorch builds (PyPI wheel vs Debian's libtorch-dev, BLAS backends).
// Prints one line per operation: median and minimum milliseconds over reps.
//
//   wtmvs_libtorch_backend_bench [reps=7] [threads=0 (all)]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/runtime.h"

namespace {

namespace F = torch::nn::functional;

void Time(const std::string& name, int reps, const std::function<void()>& op) {
  op();  // warm-up
  std::vector<double> ms;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    op();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("%-44s %9.2f ms  (min %.2f)\n", name.c_str(), ms[ms.size() / 2], ms[0]);
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 7;
  wtmvs::model::RuntimeOptions runtime;
  runtime.num_threads = argc > 2 ? std::atoi(argv[2]) : 0;
  wtmvs::model::ConfigureRuntime(runtime);
  std::printf("%s\n", wtmvs::model::DescribeRuntime().c_str());
  torch::NoGradGuard no_grad;
  torch::manual_seed(0);

  const torch::Tensor a = torch::randn({1024, 1024});
  Time("sgemm 1024^3", reps, [&] { a.matmul(a); });

  const torch::Tensor tokens = torch::randn({7680, 64});
  const torch::Tensor w = torch::randn({256, 64});
  Time("linear 7680x64 -> 256", reps, [&] { F::linear(tokens, w); });

  // Window attention at 512x640 / 4: 5 views x 80 windows x 4 heads x 256 tokens x 16.
  const torch::Tensor q = torch::randn({400, 4, 256, 16});
  Time("attention 400 windows, unchunked", reps, [&] {
    torch::softmax(torch::matmul(q, q.transpose(-2, -1)) * 0.25, -1).matmul(q);
  });
  Time("attention 400 windows, 1 window per chunk", reps, [&] {
    at::parallel_for(0, 400, 1, [&](int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) {
        const torch::Tensor qi = q[i];
        torch::softmax(torch::matmul(qi, qi.transpose(-2, -1)) * 0.25, -1).matmul(qi);
      }
    });
  });

  const torch::Tensor img = torch::randn({5, 16, 256, 320});
  const torch::Tensor k2 = torch::randn({16, 16, 3, 3});
  Time("conv2d 16->16 k3 on 5x256x320", reps, [&] { F::conv2d(img, k2, F::Conv2dFuncOptions().padding(1)); });

  const torch::Tensor vol = torch::randn({1, 8, 48, 128, 160});
  const torch::Tensor k3 = torch::randn({8, 8, 3, 3, 3});
  Time("conv3d 8->8 k3 on 48x128x160", reps, [&] { F::conv3d(vol, k3, F::Conv3dFuncOptions().padding(1)); });

  const torch::Tensor feat = torch::randn({1, 32, 128, 160});
  const torch::Tensor grid = torch::rand({1, 48 * 128, 160, 2}) * 2 - 1;
  Time("grid_sample 32ch 128x160 x48 planes", reps, [&] {
    F::grid_sample(feat, grid, F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(true));
  });
  return 0;
}
