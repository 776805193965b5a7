#include "colmap_bridge/view_selection.h"

#include <cmath>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

// Images 1..5 at x = 0, 0.4, ..., every point seen by all; image 6 far away
// sees only the first 5 points; image 7 sits next to image 1 (tiny baseline).
SparseModel MakeModel() {
  SparseModel model = testing::MakeGridModel(5, 40);
  Image far;
  far.image_id = 6;
  far.camera_id = 1;
  far.name = "far.png";
  far.tvec = Eigen::Vector3d(-3, 0, 0);
  model.images.emplace(6, far);
  Image twin = model.images.at(1);
  twin.image_id = 7;
  twin.name = "twin.png";
  twin.tvec = Eigen::Vector3d(-0.001, 0, 0);
  model.images.emplace(7, twin);
  for (auto& [id, point] : model.points3D) {
    point.track.push_back({7, 0});
    if (id <= 5) point.track.push_back({6, 0});
  }
  return model;
}

TEST(ViewSelection, ColmapRuleRanksBySharedPointsAndFiltersSmallAngles) {
  const SparseModel model = MakeModel();
  ViewSelectionOptions options;
  options.num_src_images = 10;
  const auto views = SelectSourceViews(model, options);
  ASSERT_EQ(views.size(), 7u);
  const SourceViews& v1 = views[0];
  EXPECT_EQ(v1.ref_id, 1u);
  // twin (image 7): baseline 1 mm at 5 m, far below 1 degree: filtered.
  EXPECT_EQ(std::count(v1.src_ids.begin(), v1.src_ids.end(), 7u), 0);
  // far (image 6) shares only 5 points: ranked last.
  ASSERT_EQ(v1.src_ids.size(), 5u);
  EXPECT_EQ(v1.src_ids.back(), 6u);
  EXPECT_EQ(v1.scores.front(), 40);
  EXPECT_EQ(v1.scores.back(), 5);
  options.min_triangulation_angle = 0;
  EXPECT_EQ(SelectSourceViews(model, options)[0].src_ids.size(), 6u);
  options.num_src_images = 2;
  EXPECT_EQ(SelectSourceViews(model, options)[0].src_ids, std::vector<image_t>({2, 3}));
}

TEST(ViewSelection, TriangulationAnglePercentileMatchesHandComputation) {
  const SparseModel model = MakeModel();
  const ViewGraph graph(model);
  EXPECT_EQ(graph.NumShared(1, 2), 40);
  EXPECT_EQ(graph.NumShared(2, 1), 40);
  std::vector<double> angles;
  const Eigen::Vector3d c1 = model.images.at(1).ProjectionCenter();
  const Eigen::Vector3d c3 = model.images.at(3).ProjectionCenter();
  for (const auto& [id, p] : model.points3D) {
    angles.push_back(std::acos((c1 - p.xyz).normalized().dot((c3 - p.xyz).normalized())) * 180 / M_PI);
  }
  std::sort(angles.begin(), angles.end());
  EXPECT_NEAR(graph.AnglePercentile(1, 3, 75), angles[static_cast<size_t>(std::round(0.75 * 39))], 1e-4);
}

TEST(ViewSelection, MvsnetScorePrefersAnglesNearFiveDegrees) {
  const SparseModel model = MakeModel();
  ViewSelectionOptions options;
  options.rule = ViewSelectionRule::kMvsnet;
  options.num_src_images = 3;
  // From image 1 the sources are 0.4 m apart at ~5 m: 4.6, 9.1, 13.6, 18 deg.
  // 9.1 deg (sigma2 = 10 above theta0) scores just above 4.6 deg (sigma1 = 1).
  const auto views = SelectSourceViews(model, options);
  EXPECT_EQ(views[0].src_ids, std::vector<image_t>({3, 2, 4}));
  const ViewGraph graph(model);
  double expected = 0;
  const Eigen::Vector3d c1 = model.images.at(1).ProjectionCenter();
  const Eigen::Vector3d c2 = model.images.at(2).ProjectionCenter();
  for (const auto& [id, p] : model.points3D) {
    const double theta = std::acos((c1 - p.xyz).normalized().dot((c2 - p.xyz).normalized())) * 180 / M_PI;
    const double sigma = theta <= 5 ? 1 : 10;
    expected += std::exp(-(theta - 5) * (theta - 5) / (2 * sigma * sigma));
  }
  EXPECT_NEAR(graph.MvsnetScore(1, 2, options), expected, 1e-3);
}

TEST(ViewSelection, PatchMatchConfigIsHonoured) {
  const SparseModel model = MakeModel();
  ViewSelectionOptions options;
  options.num_src_images = 4;  // fewer than the model's other images
  using S = PatchMatchProblemSpec::Sources;
  const std::vector<PatchMatchProblemSpec> specs = {
      {"img2.png", S::kList, 0, {"far.png", "img0.png"}},
      {"img0.png", S::kAuto, 20, {}},
      {"img1.png", S::kAll, 0, {}}};
  const auto views = SelectSourceViews(model, options, &specs, "cfg");
  ASSERT_EQ(views.size(), 3u);
  EXPECT_EQ(views[0].ref_id, 3u);
  EXPECT_EQ(views[0].src_ids, std::vector<image_t>({6, 1}));
  EXPECT_EQ(views[1].src_ids.size(), 4u);  // num_src_images, not the cfg's 20
  EXPECT_EQ(views[2].src_ids.size(), 6u);
  const std::vector<PatchMatchProblemSpec> bad = {{"img2.png", S::kList, 0, {"nope.png"}}};
  EXPECT_THROW(SelectSourceViews(model, options, &bad, "cfg"), InputError);
}

TEST(ViewSelection, ImagesWithoutSourcesAreDropped) {
  SparseModel model = MakeModel();
  Image lonely;
  lonely.image_id = 9;
  lonely.camera_id = 1;
  lonely.name = "lonely.png";
  model.images.emplace(9, lonely);
  const auto views = SelectSourceViews(model, ViewSelectionOptions());
  for (const auto& v : views) EXPECT_NE(v.ref_id, 9u);
}

TEST(ViewSelection, OptionsAreChecked) {
  ViewSelectionOptions options;
  options.num_src_images = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  DepthRangeOptions depth;
  depth.depth_min = 5;
  depth.depth_max = 4;
  EXPECT_THROW(depth.Check(), std::invalid_argument);
  EXPECT_THROW(ParseViewSelectionRule("best"), std::invalid_argument);
}

TEST(DepthRange, RulesOnKnownDepths) {
  std::vector<double> depths;
  for (int i = 1; i <= 200; ++i) depths.push_back(i);
  std::reverse(depths.begin(), depths.end());
  const DepthRange colmap = DepthRangeFromDepths(depths, DepthRangeRule::kColmap);
  EXPECT_DOUBLE_EQ(colmap.min, 3 * 0.75);    // index floor(200 * 0.01) = 2
  EXPECT_DOUBLE_EQ(colmap.max, 199 * 1.25);  // index floor(200 * 0.99) = 198
  const DepthRange mvsnet = DepthRangeFromDepths(depths, DepthRangeRule::kMvsnet);
  EXPECT_DOUBLE_EQ(mvsnet.min, 3.5);    // mean of 1..6 (3 %)
  EXPECT_DOUBLE_EQ(mvsnet.max, 190.5);  // mean of 181..200 (10 %)
  const DepthRange tiny = DepthRangeFromDepths({4, 2, 6}, DepthRangeRule::kMvsnet);
  EXPECT_DOUBLE_EQ(tiny.min, 2);
  EXPECT_DOUBLE_EQ(tiny.max, 4);  // at least 5 points: all three
}

TEST(DepthRange, PerImageFallbacksAndOverrides) {
  SparseModel model = MakeModel();
  DepthRangeOptions options;
  auto ranges = ComputeDepthRanges(model, options, "sparse");
  EXPECT_EQ(ranges.at(1).origin, "track points");
  EXPECT_NEAR(ranges.at(1).min, 5.0 * 0.75, 1e-9);
  EXPECT_NEAR(ranges.at(1).max, 5.39 * 1.25, 1e-9);
  // far.png has 5 track points (< 10): points in its frustum are used.
  EXPECT_EQ(ranges.at(6).origin, "frustum points");
  // An image looking away from every point: median of the others.
  Image away;
  away.image_id = 8;
  away.camera_id = 1;
  away.name = "away.png";
  away.tvec = Eigen::Vector3d(0, 0, -20);  // every point behind it
  model.images.emplace(8, away);
  ranges = ComputeDepthRanges(model, options, "sparse");
  EXPECT_EQ(ranges.at(8).origin, "median of other images");
  EXPECT_GT(ranges.at(8).max, ranges.at(8).min);
  options.depth_min = 1;
  options.depth_max = 9;
  ranges = ComputeDepthRanges(model, options, "sparse");
  EXPECT_EQ(ranges.at(8).min, 1);
  EXPECT_EQ(ranges.at(3).max, 9);
}

TEST(DepthRange, NoPointsIsAClearError) {
  SparseModel model = testing::MakeGridModel(3, 5);
  model.points3D.clear();
  try {
    ComputeDepthRanges(model, DepthRangeOptions(), "ws/sparse");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "ws/sparse");
    EXPECT_NE(std::string(e.what()).find("depth_min and depth_max"), std::string::npos);
  }
  DepthRangeOptions manual;
  manual.depth_min = 2;
  manual.depth_max = 8;
  EXPECT_EQ(ComputeDepthRanges(model, manual, "ws/sparse").at(2).origin, "override");
}

TEST(PairFile, MvsnetLayout) {
  const std::string dir = testing::CreateTestDir();
  const SparseModel model = MakeModel();
  ViewSelectionOptions options;
  options.num_src_images = 2;
  WritePairFile(dir + "/pair.txt", model, SelectSourceViews(model, options));
  const auto lines = ReadTextLines(dir + "/pair.txt");
  EXPECT_EQ(lines[0], "7");
  EXPECT_EQ(lines[1], "0");
  EXPECT_EQ(lines[2], "2 1 40 2 40");
}

}  // namespace
}  // namespace wtmvs::bridge
