#include "model/refine/patch_match_refinement.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include "model/synth/renderer.h"
#include "model/synth/scene.h"
#include "model/synth/synth_workspace.h"

namespace wtmvs::model {
namespace {

// Rendered views of the synthesizer's object scene on a short arc (three:
// 8 degrees apart), the middle one the reference, and its exact depth.
struct Views {
  GreyView reference;
  std::vector<GreyView> sources;
  bridge::Mat gt;
  std::vector<bridge::Mat> source_gt;  // the sources' exact depth
  double depth_min = 0, depth_max = 0;
};

GreyView ToGrey(const synth::RenderedView& view, const bridge::MvsCamera& camera) {
  GreyView g;
  g.width = camera.width;
  g.height = camera.height;
  g.grey = GreyFromPlanarRgb(view.image.data, g.width, g.height);
  g.camera = camera;
  return g;
}

Views MakeViews(int num_images = 3) {
  synth::SynthOptions options;
  options.num_images = num_images;
  options.width = 128;
  options.height = 96;
  options.arc_deg = 8 * (num_images - 1);
  const synth::Scene scene = synth::MakeObjectScene(0);
  const auto cameras = synth::MakeArcCameras(options);
  Views v;
  std::vector<int> order = {num_images / 2};
  for (int i = 0; i < num_images; ++i) {
    if (i != num_images / 2) order.push_back(i);
  }
  for (int i : order) {
    const synth::RenderedView view = synth::Render(scene, cameras[i], synth::RenderOptions());
    if (i == num_images / 2) {
      v.reference = ToGrey(view, cameras[i]);
      v.gt = view.depth;
    } else {
      v.sources.push_back(ToGrey(view, cameras[i]));
      v.source_gt.push_back(view.depth);
    }
  }
  double lo = 1e9, hi = 0;
  for (float d : v.gt.data) {
    if (d > 0) lo = std::min<double>(lo, d), hi = std::max<double>(hi, d);
  }
  v.depth_min = 0.9 * lo;
  v.depth_max = 1.1 * hi;
  return v;
}

// Share of the GT pixels whose depth is within `tolerance` (relative) of it.
double ShareWithin(const bridge::Mat& depth, const bridge::Mat& gt, double tolerance) {
  long long n = 0, ok = 0;
  for (size_t k = 0; k < gt.data.size(); ++k) {
    if (!(gt.data[k] > 0)) continue;
    ++n;
    if (depth.data[k] > 0 && std::abs(depth.data[k] - gt.data[k]) <= tolerance * gt.data[k]) ++ok;
  }
  return static_cast<double>(ok) / std::max<long long>(1, n);
}

// GT depth wrong by +-3 % in 16-pixel blocks: no pixel within 1 %.
bridge::Mat Disturbed(const bridge::Mat& gt) {
  bridge::Mat d = gt;
  for (int r = 0; r < gt.height; ++r) {
    for (int c = 0; c < gt.width; ++c) d.At(r, c) *= ((r / 16 + c / 16) % 2) ? 1.03f : 0.97f;
  }
  return d;
}

RefineOptions Iterations(int n) {
  RefineOptions options;
  options.num_iterations = n;
  return options;
}

TEST(PatchMatchRefinement, BringsADisturbedDepthBackToTheTruth) {
  const Views v = MakeViews();
  const bridge::Mat start = Disturbed(v.gt);
  ASSERT_EQ(ShareWithin(start, v.gt, 0.01), 0.0);
  const RefinedDepth refined = RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, Iterations(4));
  EXPECT_GT(ShareWithin(refined.depth, v.gt, 0.01), 0.7);
  EXPECT_GT(ShareWithin(refined.depth, v.gt, 0.003), 0.4);
  // A sparse window (every other pixel of a 9 x 9 one: 25 taps) does as well.
  RefineOptions sparse = Iterations(4);
  sparse.window_radius = 4;
  sparse.window_step = 2;
  EXPECT_GT(ShareWithin(RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, sparse).depth, v.gt, 0.01),
            0.7);
  // Bilateral NCC (COLMAP's weights) does as well.
  RefineOptions bilateral = Iterations(4);
  bilateral.bilateral_sigma_color = 0.2;
  EXPECT_GT(ShareWithin(RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, bilateral).depth,
                        v.gt, 0.01),
            0.7);
  // No iterations: the starting planes are only scored.
  const RefinedDepth scored = RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, Iterations(0));
  EXPECT_EQ(ShareWithin(scored.depth, v.gt, 0.01), 0.0);
}

// Where the confidence says the start is trusted, the depth stays in its band
// even when it is wrong; elsewhere it moves to the truth.
TEST(PatchMatchRefinement, TrustedPixelsStayInTheirBand) {
  const Views v = MakeViews();
  const bridge::Mat start = Disturbed(v.gt);
  bridge::Mat confidence(v.gt.width, v.gt.height, 1, 0.f);
  for (int r = 0; r < v.gt.height; ++r) {
    for (int c = 0; c < v.gt.width / 2; ++c) confidence.At(r, c) = 0.9f;  // the left half
  }
  RefineOptions options = Iterations(4);
  options.trust_band = 0.01;
  const RefinedDepth refined = RefineDepthMap(v.reference, v.sources, start, confidence, v.depth_min, v.depth_max, options);
  long long right_ok = 0, right = 0;
  for (int r = 0; r < v.gt.height; ++r) {
    for (int c = 0; c < v.gt.width; ++c) {
      const float d = refined.depth.At(r, c), s = start.At(r, c), gt = v.gt.At(r, c);
      if (!(d > 0) || !(gt > 0)) continue;
      if (c < v.gt.width / 2) {
        ASSERT_LE(std::abs(d - s), 0.0101 * s) << r << "," << c;  // 3 % off the truth, 1 % band: stays off
      } else {
        ++right;
        right_ok += std::abs(d - gt) <= 0.01 * gt;
      }
    }
  }
  EXPECT_GT(static_cast<double>(right_ok) / right, 0.7);
  EXPECT_THROW(RefineDepthMap(v.reference, v.sources, start, bridge::Mat(3, 3, 1), v.depth_min, v.depth_max, options),
               std::invalid_argument);
}

double ShareMatched(const bridge::Mat& depth) {
  return static_cast<double>(std::count_if(depth.data.begin(), depth.data.end(), [](float d) { return d > 0; })) /
         depth.data.size();
}

// The geometric term (source depth maps given): with the sources' exact
// depth the refinement ends more accurate than without it (measured 88.8
// against 78.5 % within 1 %); with depth maps 30 % off (no geometry agrees
// with them) the round trips cost so much that few pixels stay under
// max_cost (measured 19 against 56 % matched).
TEST(PatchMatchRefinement, TheGeometricTermScoresAgreementWithTheSourcesDepth) {
  const Views v = MakeViews();
  const bridge::Mat start = Disturbed(v.gt);
  std::vector<bridge::Mat> wrong = v.source_gt;
  for (bridge::Mat& d : wrong) {
    for (float& x : d.data) x *= 1.3f;
  }
  auto depth_views = [&](const std::vector<bridge::Mat>& maps) {
    std::vector<fusion::DepthView> views;
    for (size_t k = 0; k < maps.size(); ++k) views.push_back({&maps[k], v.sources[k].camera});
    return views;
  };
  const RefineOptions options = Iterations(4);
  const RefinedDepth alone = RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, options);
  const RefinedDepth right =
      RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, options, depth_views(v.source_gt));
  const RefinedDepth off =
      RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, options, depth_views(wrong));
  EXPECT_GT(ShareWithin(right.depth, v.gt, 0.01), ShareWithin(alone.depth, v.gt, 0.01) + 0.05);
  EXPECT_LT(ShareMatched(off.depth), 0.5 * ShareMatched(right.depth))
      << ShareMatched(off.depth) << " vs " << ShareMatched(right.depth);
  // No geometric weight: the photometric cost alone, whatever the maps.
  RefineOptions unweighted = options;
  unweighted.geometric_weight = 0;
  EXPECT_EQ(RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, unweighted, depth_views(wrong))
                .depth.data,
            alone.depth.data);
  EXPECT_THROW(RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, options,
                              {depth_views(wrong)[0]}),
               std::invalid_argument);
}

// The geometric pass scores only the windows that can matter
// (RefineOptions::bound_geometric_costs): the same maps, bit for bit, as
// scoring every source, with four sources of which the best two count, one
// source's depth map off (no plane agrees with it: its windows are skipped)
// and one source's map missing where the reference's left half projects
// (capped errors there).
TEST(PatchMatchRefinement, BoundedGeometricCostsGiveTheSameMaps) {
  const Views v = MakeViews(5);
  ASSERT_EQ(v.sources.size(), 4u);
  std::vector<bridge::Mat> maps = v.source_gt;
  for (float& x : maps[1].data) x *= 1.3f;
  for (int r = 0; r < maps[2].height; ++r) {
    for (int c = 0; c < maps[2].width / 2; ++c) maps[2].At(r, c) = 0;
  }
  std::vector<fusion::DepthView> depth_views;
  for (size_t k = 0; k < maps.size(); ++k) depth_views.push_back({&maps[k], v.sources[k].camera});
  const bridge::Mat start = Disturbed(v.gt);
  RefineOptions every = Iterations(3);
  every.bound_geometric_costs = false;
  RefineOptions bounded = every;
  bounded.bound_geometric_costs = true;
  for (int num_best : {1, 2, 3}) {
    every.num_best_sources = bounded.num_best_sources = num_best;
    const RefinedDepth a = RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, every, depth_views);
    const RefinedDepth b =
        RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, bounded, depth_views);
    EXPECT_EQ(a.depth.data, b.depth.data) << num_best;
    EXPECT_EQ(a.normals.data, b.normals.data) << num_best;
    EXPECT_EQ(a.cost.data, b.cost.data) << num_best;
    EXPECT_GT(ShareMatched(b.depth), 0.3) << num_best;  // a refinement that matches, not an empty map
  }
}

// Per-pixel sources (RefineOptions::pixel_sources): each pixel's planes
// scored in the 3 of its 4 sources that match its starting plane best still
// bring a disturbed depth back to the truth, and differ from scoring all;
// asking for as many as there are is scoring all, bit for bit.
TEST(PatchMatchRefinement, PerPixelSourcesMatchAsWell) {
  const Views v = MakeViews(5);
  const bridge::Mat start = Disturbed(v.gt);
  const RefineOptions all = Iterations(4);
  RefineOptions three = all, four = all;
  three.pixel_sources = 3;
  four.pixel_sources = 4;
  const RefinedDepth a = RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, all);
  const RefinedDepth b = RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, three);
  EXPECT_GT(ShareWithin(b.depth, v.gt, 0.01), 0.7);
  EXPECT_GT(ShareWithin(b.depth, v.gt, 0.01), ShareWithin(a.depth, v.gt, 0.01) - 0.03);
  EXPECT_NE(a.cost.data, b.cost.data);
  EXPECT_EQ(RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, four).depth.data, a.depth.data);
  RefineOptions too_few = all;
  too_few.pixel_sources = 1;  // fewer than the 2 best sources a cost averages
  EXPECT_THROW(RefineDepthMap(v.reference, v.sources, start, {}, v.depth_min, v.depth_max, too_few),
               std::invalid_argument);
}

TEST(PatchMatchRefinement, RandomPlanesConvergeWithoutAStartingDepth) {
  const Views v = MakeViews();
  const bridge::Mat none(v.reference.width, v.reference.height, 1, 0.f);
  const RefinedDepth refined = RefineDepthMap(v.reference, v.sources, none, {}, v.depth_min, v.depth_max, Iterations(6));
  EXPECT_GT(ShareWithin(refined.depth, v.gt, 0.01), 0.6);
}

TEST(PatchMatchRefinement, KeepsColmapsNormalContractAndFiniteMaps) {
  const Views v = MakeViews();
  const RefinedDepth refined = RefineDepthMap(v.reference, v.sources, Disturbed(v.gt), {}, v.depth_min, v.depth_max,
                                              Iterations(2));
  const Eigen::Matrix3d K_inv = v.reference.camera.K.inverse();
  long long with_depth = 0;
  for (int r = 0; r < v.gt.height; ++r) {
    for (int c = 0; c < v.gt.width; ++c) {
      const float d = refined.depth.At(r, c), cost = refined.cost.At(r, c);
      ASSERT_TRUE(std::isfinite(d) && std::isfinite(cost));
      ASSERT_GE(cost, 0.f);
      ASSERT_LE(cost, 2.f);
      const Eigen::Vector3d n(refined.normals.At(r, c, 0), refined.normals.At(r, c, 1), refined.normals.At(r, c, 2));
      if (!(d > 0)) {
        ASSERT_EQ(n, Eigen::Vector3d::Zero());
        continue;
      }
      ++with_depth;
      ASSERT_LE(cost, 0.5f);
      ASSERT_NEAR(n.norm(), 1.0, 1e-5);
      ASSERT_LT(n.dot(K_inv * Eigen::Vector3d(c, r, 1)), 0);
    }
  }
  EXPECT_GT(with_depth, v.gt.width * v.gt.height / 4);
}

TEST(PatchMatchRefinement, UntexturedWindowsGetNoDepth) {
  Views v = MakeViews();
  for (int r = 20; r < 60; ++r) {
    for (int c = 30; c < 90; ++c) v.reference.grey[static_cast<size_t>(r) * v.reference.width + c] = 0.5f;
  }
  const RefinedDepth refined = RefineDepthMap(v.reference, v.sources, v.gt, {}, v.depth_min, v.depth_max, Iterations(2));
  for (int r = 20 + 3; r < 60 - 3; ++r) {
    for (int c = 30 + 3; c < 90 - 3; ++c) {
      ASSERT_EQ(refined.depth.At(r, c), 0.f) << r << "," << c;
      ASSERT_EQ(refined.cost.At(r, c), 2.f);
    }
  }
  EXPECT_GT(ShareWithin(refined.depth, v.gt, 0.01), 0.3);  // the textured rest is matched
}

TEST(PatchMatchRefinement, SameMapsOnOneThreadAndTwo) {
  const Views v = MakeViews();
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const RefinedDepth one = RefineDepthMap(v.reference, v.sources, Disturbed(v.gt), {}, v.depth_min, v.depth_max, Iterations(2));
  at::set_num_threads(2);
  const RefinedDepth two = RefineDepthMap(v.reference, v.sources, Disturbed(v.gt), {}, v.depth_min, v.depth_max, Iterations(2));
  at::set_num_threads(threads);
  EXPECT_EQ(one.depth.data, two.depth.data);
  EXPECT_EQ(one.normals.data, two.normals.data);
  RefineOptions other = Iterations(2);
  other.seed = 7;
  const RefinedDepth reseeded = RefineDepthMap(v.reference, v.sources, Disturbed(v.gt), {}, v.depth_min, v.depth_max, other);
  EXPECT_NE(one.depth.data, reseeded.depth.data);
}

TEST(PatchMatchRefinement, BadInputIsAClearError) {
  const Views v = MakeViews();
  const bridge::Mat wrong_size(10, 10, 1, 1.f);
  EXPECT_THROW(RefineDepthMap(v.reference, v.sources, wrong_size, {}, v.depth_min, v.depth_max, Iterations(1)),
               std::invalid_argument);
  EXPECT_THROW(RefineDepthMap(v.reference, {}, v.gt, {}, v.depth_min, v.depth_max, Iterations(1)), std::invalid_argument);
  EXPECT_THROW(RefineDepthMap(v.reference, v.sources, v.gt, {}, 2.0, 1.0, Iterations(1)), std::invalid_argument);
  RefineOptions options;
  EXPECT_NO_THROW(options.Check());
  EXPECT_TRUE(options.enabled());  // on by default
  for (auto bad : {+[](RefineOptions* o) { o->num_iterations = -1; }, +[](RefineOptions* o) { o->window_radius = 0; },
                   +[](RefineOptions* o) { o->window_step = 0; }, +[](RefineOptions* o) { o->window_step = 4; },
                   +[](RefineOptions* o) { o->num_best_sources = 0; }, +[](RefineOptions* o) { o->max_cost = 2.5; },
                   +[](RefineOptions* o) { o->init = "zeros"; }, +[](RefineOptions* o) { o->depth_perturbation = -1; },
                   +[](RefineOptions* o) { o->normal_perturbation_deg = 100; },
                   +[](RefineOptions* o) { o->trust_band = 1; }, +[](RefineOptions* o) { o->trust_confidence = -1; }}) {
    RefineOptions o;
    bad(&o);
    EXPECT_THROW(o.Check(), std::invalid_argument);
  }
}

}  // namespace
}  // namespace wtmvs::model
