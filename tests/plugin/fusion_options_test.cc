#include "plugin/fusion_options.h"

#include <gtest/gtest.h>

#include "tests/testing/testing.h"

namespace wtmvs::plugin {
namespace {

using Args = testing::Argv;

TEST(FusionOptions, OneSetOfOptionsDrivesBothFusionsAndTheMesher) {
  OptionManager manager("test");
  FusionOptionArgs args;
  AddFusionOptions(&manager, &args);
  Args argv({"test", "--StereoFusion.max_reproj_error", "1.5", "--StereoFusion.check_num_images", "20",
             "--StereoFusion.min_num_pixels", "3", "--WTMVS.fusion_mode", "dynamic", "--PoissonMeshing.trim", "0"});
  ASSERT_TRUE(manager.Parse(argv.argc(), argv.argv()));
  fusion::StereoFusionRunnerOptions colmap;
  fusion::BuiltinFusionOptions builtin;
  std::vector<std::pair<std::string, std::string>> poisson;
  FinishFusionOptions(args, &colmap, &builtin, &poisson);
  EXPECT_EQ(colmap.min_num_pixels, 3);
  EXPECT_EQ(builtin.min_num_pixels, 3);
  EXPECT_EQ(builtin.mode, "dynamic");
  EXPECT_DOUBLE_EQ(builtin.max_reproj_error, 1.5);
  EXPECT_EQ(builtin.check_num_images, 20);
  EXPECT_DOUBLE_EQ(builtin.max_depth_error, 0.01);  // not given: COLMAP's default
  // Only the given options go to colmap, so COLMAP keeps its own defaults.
  const std::vector<std::pair<std::string, std::string>> expected = {{"check_num_images", "20"},
                                                                     {"max_reproj_error", "1.5"}};
  EXPECT_EQ(colmap.stereo_fusion_options, expected);
  EXPECT_EQ(poisson, (std::vector<std::pair<std::string, std::string>>{{"trim", "0"}}));
}

TEST(FusionOptions, ANonNumberIsRejectedWithTheOptionName) {
  OptionManager manager("test");
  FusionOptionArgs args;
  AddFusionOptions(&manager, &args);
  Args argv({"test", "--StereoFusion.max_depth_error", "tight"});
  ASSERT_TRUE(manager.Parse(argv.argc(), argv.argv()));
  fusion::StereoFusionRunnerOptions colmap;
  fusion::BuiltinFusionOptions builtin;
  std::vector<std::pair<std::string, std::string>> poisson;
  try {
    FinishFusionOptions(args, &colmap, &builtin, &poisson);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--StereoFusion.max_depth_error"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wtmvs::plugin
