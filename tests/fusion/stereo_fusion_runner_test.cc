#include "fusion/stereo_fusion_runner.h"

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/ply_io.h"
#include "model/synth/synth_workspace.h"
#include "tests/testing/testing.h"

namespace wtmvs::fusion {
namespace {

TEST(StereoFusionRunner, FusesGroundTruthMapsAndReportsThePointCount) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  synth::SynthOptions options;
  options.num_images = 3;
  options.width = 96;
  options.height = 64;
  options.num_points = 800;
  options.write_gt_as_stereo = true;
  synth::SynthesizeWorkspace(dir, options);
  StereoFusionRunnerOptions runner;
  runner.stereo_fusion_options = {{"num_threads", "1"}};
  // 3 images: the default min_num_pixels 5 is clamped to 4 (3 + 1); COLMAP
  // with 5 would fuse nothing.
  const StereoFusionResult result = RunStereoFusion(dir, dir + "/fused.ply", 3, runner);
  ASSERT_EQ(result.exit_code, 0);
  EXPECT_GT(result.num_points, 100);
  EXPECT_EQ(static_cast<long long>(bridge::ReadPly(dir + "/fused.ply").size()), result.num_points);
  runner.input_type = "photometric";  // no photometric maps: COLMAP skips every image
  EXPECT_EQ(RunStereoFusion(dir, dir + "/p.ply", 3, runner).num_points, 0);
}

TEST(StereoFusionRunner, OptionsAreChecked) {
  StereoFusionRunnerOptions runner;
  runner.input_type = "foo";
  EXPECT_THROW(runner.Check(), std::invalid_argument);
  runner = StereoFusionRunnerOptions();
  runner.colmap_binary = "/nonexistent/colmap";
  // A missing binary: the child cannot exec and exits 127.
  EXPECT_EQ(RunStereoFusion("/tmp", "/tmp/x.ply", 3, runner).exit_code, 127);
}

}  // namespace
}  // namespace wtmvs::fusion
