#include "plugin/fusion_options.h"

#include <stdexcept>
#include <string>
#include <vector>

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
  // Only the given options and the dense preset's traversal go to colmap, so
  // COLMAP keeps its own defaults for the rest.
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"check_num_images", "20"}, {"max_reproj_error", "1.5"}, {"max_traversal_depth", "2"}};
  EXPECT_EQ(colmap.stereo_fusion_options, expected);
  EXPECT_EQ(builtin.max_traversal_depth, 2);
  EXPECT_EQ(poisson, (std::vector<std::pair<std::string, std::string>>{{"trim", "0"}}));
}

TEST(FusionOptions, PresetsSetDefaultsThatExplicitOptionsOverride) {
  auto finish = [](const std::vector<std::string>& extra, fusion::StereoFusionRunnerOptions* colmap,
                   fusion::BuiltinFusionOptions* builtin) {
    OptionManager manager("test");
    FusionOptionArgs args;
    AddFusionOptions(&manager, &args);
    std::vector<std::string> words = {"test"};
    words.insert(words.end(), extra.begin(), extra.end());
    Args argv(words);
    if (!manager.Parse(argv.argc(), argv.argv())) throw std::invalid_argument("parse failed");
    std::vector<std::pair<std::string, std::string>> poisson;
    FinishFusionOptions(args, colmap, builtin, &poisson);
  };
  fusion::StereoFusionRunnerOptions colmap;
  fusion::BuiltinFusionOptions builtin;
  finish({}, &colmap, &builtin);  // default: dense
  EXPECT_EQ(colmap.min_num_pixels, 2);
  EXPECT_EQ(colmap.stereo_fusion_options,
            (std::vector<std::pair<std::string, std::string>>{{"max_traversal_depth", "2"}}));
  EXPECT_EQ(builtin.max_traversal_depth, 2);
  colmap = {};
  builtin = {};
  finish({"--WTMVS.fusion_preset", "colmap"}, &colmap, &builtin);  // COLMAP's own defaults
  EXPECT_EQ(colmap.min_num_pixels, 5);
  EXPECT_TRUE(colmap.stereo_fusion_options.empty());
  EXPECT_EQ(builtin.max_traversal_depth, fusion::BuiltinFusionOptions().max_traversal_depth);
  colmap = {};
  builtin = {};
  finish({"--StereoFusion.max_traversal_depth", "7", "--StereoFusion.min_num_pixels", "4"}, &colmap, &builtin);
  EXPECT_EQ(colmap.min_num_pixels, 4);
  EXPECT_EQ(colmap.stereo_fusion_options,
            (std::vector<std::pair<std::string, std::string>>{{"max_traversal_depth", "7"}}));
  EXPECT_THROW(finish({"--WTMVS.fusion_preset", "sparse"}, &colmap, &builtin), std::invalid_argument);
  EXPECT_THROW(finish({"--StereoFusion.min_num_pixels", "0"}, &colmap, &builtin), std::invalid_argument);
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
