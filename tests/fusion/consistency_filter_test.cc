#include "fusion/consistency_filter.h"

#include <gtest/gtest.h>

#include "model/synth/synth_workspace.h"

namespace wtmvs::fusion {
namespace {

synth::SynthResult Scene() {
  synth::SynthOptions options;
  options.num_images = 5;
  options.width = 96;
  options.height = 72;
  options.arc_deg = 30;
  options.num_points = 0;
  return synth::SynthesizeScene(options);
}

int Valid(const bridge::Mat& m) {
  int n = 0;
  for (float v : m.data) n += v > 0;
  return n;
}

TEST(ConsistencyFilter, GroundTruthSurvivesAndAWrongViewIsRejected) {
  const synth::SynthResult scene = Scene();
  std::vector<bridge::Mat> depths;
  for (const auto& view : scene.views) depths.push_back(view.depth);
  for (float& v : depths[3].data) v *= 1.05f;  // view 3 is 5 % off
  std::vector<DepthView> views;
  for (size_t i = 0; i < depths.size(); ++i) views.push_back({&depths[i], scene.cameras[i]});
  ConsistencyFilterOptions options;
  bridge::Mat count;
  const bridge::Mat good = FilterDepthMap(2, views, {0, 1, 4}, options, &count);
  // Pixels seen by at least two of the three neighbours: almost all of them.
  EXPECT_GT(Valid(good), 0.85 * Valid(depths[2]));
  for (int i = 0; i < good.width * good.height; ++i) {
    if (good.data[i] > 0) EXPECT_EQ(good.data[i], depths[2].data[i]);
  }
  // The 5 % view agrees with nobody.
  const bridge::Mat bad = FilterDepthMap(3, views, {1, 2, 4}, options);
  EXPECT_LT(Valid(bad), 0.02 * Valid(depths[3]));
  // Requiring all three neighbours fails when one of them is the wrong view.
  options.min_num_consistent = 3;
  EXPECT_LT(Valid(FilterDepthMap(2, views, {1, 3, 4}, options)), 0.05 * Valid(depths[2]));
  options.min_num_consistent = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

TEST(ConsistencyFilter, WorksOnMapsSmallerThanTheImage) {
  const synth::SynthResult scene = Scene();
  // Half-size maps with K scaled per axis, from the renderer at that size.
  std::vector<bridge::Mat> depths;
  std::vector<DepthView> views;
  depths.reserve(5);
  for (size_t i = 0; i < 5; ++i) {
    const bridge::MvsCamera small = scene.cameras[i].Rescaled(48, 36);
    depths.push_back(synth::Render(scene.scene, small, synth::RenderOptions()).depth);
    views.push_back({&depths.back(), small});
  }
  const bridge::Mat good = FilterDepthMap(2, views, {0, 1, 3, 4}, ConsistencyFilterOptions());
  EXPECT_GT(Valid(good), 0.85 * Valid(depths[2]));
}

TEST(ConsistencyFilter, NeighboursBelowTheTriangulationAngleAreNoWitnesses) {
  // A fronto-parallel plane at depth 10 seen by a reference and four cameras
  // beside it: 1 unit away (the rays meet at 4.1-5.7 deg over the image) and
  // 3 units away (11.5-17.1 deg). Exact depth maps: 10 everywhere.
  const int width = 64, height = 48;
  std::vector<bridge::Mat> depths(5, bridge::Mat(width, height, 1, 10.f));
  std::vector<DepthView> views;
  for (const double x : {0.0, -1.0, 1.0, -3.0, 3.0}) {
    bridge::MvsCamera camera;
    camera.width = width;
    camera.height = height;
    camera.K << 60, 0, 31.5, 0, 60, 23.5, 0, 0, 1;
    camera.t = Eigen::Vector3d(-x, 0, 0);  // centre (x, 0, 0)
    views.push_back({&depths[views.size()], camera});
  }
  ConsistencyFilterOptions options;
  const int near = Valid(FilterDepthMap(0, views, {1, 2}, options));  // no angle: what both neighbours see
  const int far = Valid(FilterDepthMap(0, views, {3, 4}, options));
  ASSERT_GT(near, 0.8 * width * height);
  ASSERT_GT(far, 0.4 * width * height);
  options.min_triangulation_angle_deg = 8;
  EXPECT_EQ(Valid(FilterDepthMap(0, views, {1, 2}, options)), 0);
  EXPECT_EQ(Valid(FilterDepthMap(0, views, {3, 4}, options)), far);
  // One wide witness is not two.
  EXPECT_EQ(Valid(FilterDepthMap(0, views, {1, 4}, options)), 0);
  options.min_num_consistent = 1;
  EXPECT_GT(Valid(FilterDepthMap(0, views, {1, 4}, options)), 0.7 * width * height);
  // Below their angle the near neighbours count again.
  options.min_num_consistent = 2;
  options.min_triangulation_angle_deg = 4;
  EXPECT_EQ(Valid(FilterDepthMap(0, views, {1, 2}, options)), near);
  options.min_triangulation_angle_deg = 90;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::fusion
