// `--WTMVS.device cuda` against the CPU: the shipped weights on a held-out
// synthesized scene, the same `dense` run on both devices, the photometric
// depth maps compared pixel by pixel. Skipped where LibTorch sees no GPU
// (CI, these CPU machines) unless WTMVS_REQUIRE_CUDA=1, which the device
// script (examples/device/run_device_checks.sh) sets so that a GPU machine
// cannot pass by skipping.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/workspace.h"
#include "model/dense_controller.h"
#include "model/runtime.h"
#include "model/synth/synth_workspace.h"
#include "tests/testing/testing.h"

namespace wtmvs {
namespace {

// Held-out scene 5001 (never a training seed), 8 views of 320x256.
void MakeScene(const std::string& dir) {
  synth::SynthOptions options;
  options.seed = 5001;
  options.num_images = 8;
  options.width = 320;
  options.height = 256;
  options.arc_deg = 60;
  synth::SynthesizeWorkspace(dir, options);
}

void RunOn(const std::string& ws, const std::string& device) {
  model::DenseOptions options;
  options.workspace_path = ws;
  options.fusion = "none";
  options.min_confidence = 0;  // every pixel
  options.device = device;
  options.num_threads = 2;
  options.refine.num_iterations = 0;  // the network's maps: the refinement runs on the CPU for both
  options.refine.geometric_iterations = 0;
  model::RunDense(options);
}

TEST(CudaDevice, PhotometricMapsAgreeWithTheCpu) {
  if (!model::CudaAvailable()) {
    if (testing::CudaRequired()) FAIL() << "WTMVS_REQUIRE_CUDA=1 but LibTorch sees no CUDA device";
    GTEST_SKIP() << "no CUDA device";
  }
  const std::string dir = testing::CreateTestDir();
  MakeScene(dir + "/cpu");
  MakeScene(dir + "/cuda");
  RunOn(dir + "/cpu", "cpu");
  RunOn(dir + "/cuda", "cuda");

  const bridge::Workspace cpu(dir + "/cpu"), cuda(dir + "/cuda");
  std::vector<double> relative;
  for (const auto& [id, image] : cpu.Model().images) {
    const bridge::Mat a = bridge::ReadMat(cpu.DepthMapPath(image.name, bridge::InputType::kPhotometric),
                                          bridge::MapKind::kDepth);
    const bridge::Mat b = bridge::ReadMat(cuda.DepthMapPath(image.name, bridge::InputType::kPhotometric),
                                          bridge::MapKind::kDepth);
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    for (size_t i = 0; i < a.data.size(); ++i) {
      ASSERT_TRUE(std::isfinite(b.data[i]));
      if (a.data[i] > 0) relative.push_back(std::abs(b.data[i] - a.data[i]) / a.data[i]);
    }
  }
  ASSERT_FALSE(relative.empty());
  std::sort(relative.begin(), relative.end());
  const auto share_within = [&](double tolerance) {
    return static_cast<double>(std::upper_bound(relative.begin(), relative.end(), tolerance) - relative.begin()) /
           relative.size();
  };
  std::printf("CPU vs CUDA depth, %zu pixels: median relative difference %.2e, within 1e-4 %.4f, within 1e-3 %.4f, "
              "within 1e-2 %.4f\n",
              relative.size(), relative[relative.size() / 2], share_within(1e-4), share_within(1e-3),
              share_within(1e-2));
  // The stated tolerance (docs/benchmarks.md, GPU section): cuDNN's
  // convolutions and TF32 change the sums' order, and winner-take-all flips
  // between near-tied hypotheses move a few pixels by a hypothesis interval.
  EXPECT_LT(relative[relative.size() / 2], 1e-4);
  EXPECT_GT(share_within(1e-3), 0.98);
  EXPECT_GT(share_within(1e-2), 0.995);
}

}  // namespace
}  // namespace wtmvs
