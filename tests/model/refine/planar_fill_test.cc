#include "model/refine/planar_fill.h"

#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "model/refine/patch_match_refinement.h"

namespace wtmvs::model {
namespace {

// Analytic scenes seen by a reference camera at the origin and three sources
// 0.5 units beside it (9-18 pixels of disparity; world = the reference's
// camera frame): a scene maps a ray (origin, direction) to the world point it
// hits and that point's grey level.
struct Hit {
  bool hit = false;
  Eigen::Vector3d X;
  float grey = 0;
};
using Scene = std::function<Hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction)>;

constexpr int kWidth = 128, kHeight = 96;

bridge::MvsCamera Camera(const Eigen::Vector3d& centre) {
  bridge::MvsCamera cam;
  cam.width = kWidth;
  cam.height = kHeight;
  cam.K << 110, 0, 63.5, 0, 110, 47.5, 0, 0, 1;
  cam.t = -centre;  // R = identity
  return cam;
}

// A textured grey level of world point X (several frequencies, no repetition
// within the image).
float Texture(const Eigen::Vector3d& X) {
  return static_cast<float>(0.5 + 0.18 * std::sin(5.1 * X.x() + 2.3 * X.y()) +
                            0.14 * std::sin(9.7 * X.y() - 3.9 * X.x() + 1.0) +
                            0.08 * std::sin(17.3 * X.x() + 13.1 * X.y() + 2.0));
}

// The plane n . X = offset, textured but for a uniform rectangle |X.x - 0.1| < 0.9,
// |X.y + 0.05| < 0.7 (about 40 x 30 pixels at depth 5).
Hit PlaneWithUniformPatch(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.15, -0.1, -1).normalized();
  const double offset = n.dot(Eigen::Vector3d(0, 0, 5));
  const double s = (offset - n.dot(o)) / n.dot(d);
  Hit h;
  if (!(s > 0)) return h;
  h.hit = true;
  h.X = o + s * d;
  const bool uniform = std::abs(h.X.x() - 0.1) < 0.9 && std::abs(h.X.y() + 0.05) < 0.7;
  h.grey = uniform ? 0.42f : Texture(h.X);
  return h;
}

// A uniform card (a fronto-parallel square at depth 3) over a textured
// background plane at depth 6.
Hit UniformCardOverBackground(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  Hit h;
  const double s_card = (3 - o.z()) / d.z();
  const Eigen::Vector3d card = o + s_card * d;
  if (std::abs(card.x() + 0.05) < 0.6 && std::abs(card.y()) < 0.45) {
    h.hit = true;
    h.X = card;
    h.grey = 0.3f;
    return h;
  }
  const double s = (6 - o.z()) / d.z();
  h.hit = true;
  h.X = o + s * d;
  h.grey = Texture(h.X);
  return h;
}

struct Views {
  GreyView reference;
  std::vector<GreyView> sources;
  bridge::Mat gt;
  bridge::Mat uniform;  // 1 where the reference sees a uniform part of the scene
};

GreyView Render(const Scene& scene, const bridge::MvsCamera& cam, bridge::Mat* depth) {
  GreyView v;
  v.width = kWidth;
  v.height = kHeight;
  v.camera = cam;
  v.grey.assign(kWidth * kHeight, 0.f);
  if (depth != nullptr) *depth = bridge::Mat(kWidth, kHeight, 1);
  const Eigen::Vector3d centre = cam.Center();
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const Hit h = scene(centre, cam.K.inverse() * Eigen::Vector3d(c, r, 1));
      if (!h.hit) continue;
      v.grey[r * kWidth + c] = h.grey;
      if (depth != nullptr) depth->At(r, c) = static_cast<float>(h.X.z() - centre.z());
    }
  }
  return v;
}

Views MakeViews(const Scene& scene) {
  Views v;
  v.reference = Render(scene, Camera({0, 0, 0}), &v.gt);
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d(-0.5, 0, 0), Eigen::Vector3d(0, 0.5, 0)}) {
    v.sources.push_back(Render(scene, Camera(c), nullptr));
  }
  return v;
}

// Which reference pixels see the uniform part: their 7 x 7 window is flat.
bridge::Mat FlatWindows(const GreyView& v) {
  bridge::Mat flat(kWidth, kHeight, 1);
  for (int r = 3; r < kHeight - 3; ++r) {
    for (int c = 3; c < kWidth - 3; ++c) {
      float lo = 1, hi = 0;
      for (int dr = -3; dr <= 3; ++dr) {
        for (int dc = -3; dc <= 3; ++dc) {
          lo = std::min(lo, v.grey[(r + dr) * kWidth + c + dc]);
          hi = std::max(hi, v.grey[(r + dr) * kWidth + c + dc]);
        }
      }
      flat.At(r, c) = hi - lo < 1e-6f;
    }
  }
  return flat;
}

struct Scores {
  long long region = 0, within = 0, with_depth = 0;
};

// Over the flat-window pixels: how many have a depth, how many within 1 % of the truth.
Scores ScoreFlat(const bridge::Mat& depth, const Views& v, const bridge::Mat& flat) {
  Scores s;
  for (size_t k = 0; k < depth.data.size(); ++k) {
    if (!(flat.data[k] > 0)) continue;
    ++s.region;
    if (!(depth.data[k] > 0)) continue;
    ++s.with_depth;
    s.within += std::abs(depth.data[k] - v.gt.data[k]) <= 0.01 * v.gt.data[k];
  }
  return s;
}

RefineOptions Options(bool fill) {
  RefineOptions o;
  o.num_iterations = 4;
  o.planar_fill = fill;
  o.segment_planes = false;  // the fill alone; the segment planes' own tests turn them on
  return o;
}

// The network's depth, wrong by 3 % (no pixel within 1 %).
bridge::Mat Start(const bridge::Mat& gt) {
  bridge::Mat d = gt;
  for (int r = 0; r < gt.height; ++r) {
    for (int c = 0; c < gt.width; ++c) d.At(r, c) *= ((r / 16 + c / 16) % 2) ? 1.03f : 0.97f;
  }
  return d;
}

TEST(PlanarFill, AUniformPatchOfATexturedPlaneTakesThePlane) {
  const Views v = MakeViews(PlaneWithUniformPatch);
  const bridge::Mat flat = FlatWindows(v.reference);
  const bridge::Mat start = Start(v.gt);
  const Scores without =
      ScoreFlat(RefineDepthMap(v.reference, v.sources, start, {}, 3, 8, Options(false)).depth, v, flat);
  const Scores with = ScoreFlat(RefineDepthMap(v.reference, v.sources, start, {}, 3, 8, Options(true)).depth, v, flat);
  ASSERT_GT(without.region, 500);
  // Without the fill NCC has nothing to match: the patch stays without depth.
  EXPECT_EQ(without.with_depth, 0);
  // With it, the patch takes the plane around it.
  EXPECT_GT(static_cast<double>(with.within) / with.region, 0.9) << with.within << " of " << with.region;
}

// A uniform card over a textured background: the windows on the card's top
// and bottom rims are dominated by the background's texture and match at
// its depth (PatchMatch's edge fattening), so the card's matched rim does not
// agree on one plane; the card must not take the background's plane.
TEST(PlanarFill, AUniformCardDoesNotTakeTheBackgroundsPlane) {
  const Views v = MakeViews(UniformCardOverBackground);
  const bridge::Mat flat = FlatWindows(v.reference);
  const Scores with =
      ScoreFlat(RefineDepthMap(v.reference, v.sources, Start(v.gt), {}, 2, 8, Options(true)).depth, v, flat);
  ASSERT_GT(with.region, 300);
  EXPECT_LE(with.with_depth - with.within, with.region / 50) << with.with_depth - with.within << " wrong of " << with.region;
}

// Anchors around a segment that lie on no common plane: nothing is filled.
TEST(PlanarFill, NoPlaneWhereTheAnchorsDisagree) {
  const int W = 40, H = 30;
  std::vector<float> mean(W * H, 0.5f), stddev(W * H, 0.1f), lower(W * H, 0.1f), upper(W * H, 100.f);
  std::vector<double> depth(W * H, 0);
  std::vector<Eigen::Vector3d> normal(W * H, Eigen::Vector3d(0, 0, -1));
  std::vector<float> cost(W * H, 0.1f);
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      const int i = r * W + c;
      depth[i] = 2 + ((r * 7 + c * 13) % 11);  // matched pixels at scattered depths 2 to 12
      if (r >= 8 && r < 22 && c >= 10 && c < 30) stddev[i] = 0, cost[i] = 2, depth[i] = 0;  // the segment
    }
  }
  PlanarFillInput in;
  in.width = W;
  in.height = H;
  in.K_inv << 0.02, 0, -0.4, 0, 0.02, -0.3, 0, 0, 1;
  in.grey = &mean;
  in.window_mean = &mean;
  in.window_stddev = &stddev;
  in.lower = &lower;
  in.upper = &upper;
  PlanarFillOptions options;
  EXPECT_EQ(FillUntexturedByPlanes(in, options, &depth, &normal, &cost), 0);
  // The same anchors on one plane (depth 5 everywhere): the segment is filled.
  for (int i = 0; i < W * H; ++i) {
    if (cost[i] < 1) depth[i] = 5;
  }
  EXPECT_EQ(FillUntexturedByPlanes(in, options, &depth, &normal, &cost), 14 * 20);
  for (int i = 0; i < W * H; ++i) ASSERT_NEAR(depth[i], 5, 1e-6);
  std::vector<float> short_map(3);
  in.lower = &short_map;
  EXPECT_THROW(FillUntexturedByPlanes(in, options, &depth, &normal, &cost), std::invalid_argument);
}

// A uniform segment W x H (all of a small image) for SnapSegmentsToPlanes,
// with camera rays K^-1 (c, r, 1); each test sets its depths.
struct Segment {
  static constexpr int W = 60, H = 40;
  std::vector<float> mean = std::vector<float>(W * H, 0.5f), stddev = std::vector<float>(W * H, 0.f);
  std::vector<double> depth = std::vector<double>(W * H, 0);
  std::vector<Eigen::Vector3d> normal = std::vector<Eigen::Vector3d>(W * H, Eigen::Vector3d(0, 0, -1));
  std::vector<char> moved = std::vector<char>(W * H, 0);
  PlanarFillInput in;
  Segment() {
    in.width = W;
    in.height = H;
    in.K_inv << 0.02, 0, -0.6, 0, 0.02, -0.4, 0, 0, 1;
    in.grey = &mean;
    in.window_mean = &mean;
    in.window_stddev = &stddev;
  }
  Eigen::Vector3d Ray(int i) const { return in.K_inv * Eigen::Vector3d(i % W, i / W, 1); }
};

// The depth along `ray` of the tilted plane n . X = offset.
double PlaneDepth(const Eigen::Vector3d& ray) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  return n.dot(Eigen::Vector3d(0, 0, 5)) / n.dot(ray);
}

// Tolerances for faces at depth ~5 (scene units): agreement within 1.5 % of
// the depth, moves of at most 5 %.
SegmentPlaneOptions SnapOptions() {
  SegmentPlaneOptions o;
  o.tolerance = 0.075;
  o.max_change = 0.25;
  return o;
}

// Deterministic scatter, uniform in [-1, 1], one value per pixel.
double Scatter(int i) {
  static const std::vector<double> values = [] {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uniform(-1, 1);
    std::vector<double> v(Segment::W * Segment::H);
    for (double& x : v) x = uniform(rng);
    return v;
  }();
  return values[i];
}

// A uniform face whose depths scatter by up to 3 % around its plane (as the
// sweeps and the network leave it): its pixels move onto the plane.
TEST(SegmentPlanes, AScatteredFaceMovesOntoItsPlane) {
  Segment s;
  long long within_before = 0;
  for (int i = 0; i < Segment::W * Segment::H; ++i) {
    const double truth = PlaneDepth(s.Ray(i));
    s.depth[i] = truth * (1 + 0.03 * Scatter(i));
    within_before += std::abs(s.depth[i] - truth) <= 0.003 * truth;
  }
  const SegmentPlaneOptions options = SnapOptions();
  const int moved = SnapSegmentsToPlanes(s.in, options, &s.depth, &s.normal, &s.moved);
  EXPECT_EQ(moved, Segment::W * Segment::H);
  long long within_after = 0;
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  for (int i = 0; i < Segment::W * Segment::H; ++i) {
    const double truth = PlaneDepth(s.Ray(i));
    within_after += std::abs(s.depth[i] - truth) <= 0.003 * truth;
    ASSERT_GT(s.normal[i].dot(n), 0.99) << i;
    ASSERT_TRUE(s.moved[i]);
  }
  EXPECT_LT(within_before, Segment::W * Segment::H / 5);
  EXPECT_GT(within_after, 0.95 * Segment::W * Segment::H) << within_after;
}

// Depths on no plane (scattered over 2 to 12), or with too few of them on
// one: nothing moves.
TEST(SegmentPlanes, NoPlaneWhereTooFewPixelsAgree) {
  Segment s;
  for (int i = 0; i < Segment::W * Segment::H; ++i) s.depth[i] = 2 + ((i / Segment::W) * 7 + (i % Segment::W) * 13) % 11;
  const std::vector<double> before = s.depth;
  EXPECT_EQ(SnapSegmentsToPlanes(s.in, SnapOptions(), &s.depth, &s.normal, &s.moved), 0);
  EXPECT_EQ(s.depth, before);
  // A fifth of the pixels on the plane, the rest scattered far from it: under min_share (0.3).
  for (int i = 0; i < Segment::W * Segment::H; ++i) {
    s.depth[i] = i % 5 == 0 ? PlaneDepth(s.Ray(i)) : PlaneDepth(s.Ray(i)) * (1.1 + 0.5 * std::abs(Scatter(i)));
  }
  EXPECT_EQ(SnapSegmentsToPlanes(s.in, SnapOptions(), &s.depth, &s.normal, &s.moved), 0);
  SegmentPlaneOptions lax = SnapOptions();
  lax.min_share = 0.15;
  EXPECT_GT(SnapSegmentsToPlanes(s.in, lax, &s.depth, &s.normal, &s.moved), 0);
}

// Half the segment on the plane, half 20 % behind it (one uniform colour over
// two surfaces): no pixel moves by more than max_change, pixels without depth
// stay without, and the surface off the plane keeps its depths.
TEST(SegmentPlanes, NoPixelMovesFartherThanMaxChange) {
  Segment s;
  for (int i = 0; i < Segment::W * Segment::H; ++i) {
    const double truth = PlaneDepth(s.Ray(i));
    s.depth[i] = (i % Segment::W) < Segment::W / 2 ? truth * (1 + 0.01 * Scatter(i)) : 1.2 * truth;
  }
  s.depth[5] = 0;
  const std::vector<double> before = s.depth;
  const SegmentPlaneOptions options = SnapOptions();
  EXPECT_GT(SnapSegmentsToPlanes(s.in, options, &s.depth, &s.normal, &s.moved), 0);
  int moved_behind = 0;
  for (int i = 0; i < Segment::W * Segment::H; ++i) {
    ASSERT_LE(std::abs(s.depth[i] - before[i]), options.max_change + 1e-12) << i;
    moved_behind += (i % Segment::W) >= Segment::W / 2 && s.depth[i] != before[i];
  }
  EXPECT_EQ(s.depth[5], 0);
  // The plane found is one of the two surfaces; the other is 20 % off it, beyond max_change.
  const bool took_front = s.depth[0] != before[0];
  if (took_front) {
    EXPECT_EQ(moved_behind, 0);
  }
  std::vector<float> short_map(3);
  s.in.window_stddev = &short_map;
  EXPECT_THROW(SnapSegmentsToPlanes(s.in, options, &s.depth, &s.normal, &s.moved), std::invalid_argument);
}

// A uniform cylinder-like face (depth quadratic across it): a plane agrees
// with over half of it, but a quadric fits it far better, so with the
// curvature test it keeps its depths; without the test it is flattened.
TEST(SegmentPlanes, ACurvedFaceKeepsItsDepths) {
  Segment s;
  for (int i = 0; i < Segment::W * Segment::H; ++i) {
    const double x = ((i % Segment::W) - 30) / 30.0;
    s.depth[i] = PlaneDepth(s.Ray(i)) + 0.2 * x * x;
  }
  const std::vector<double> before = s.depth;
  SegmentPlaneOptions flat_only = SnapOptions();
  EXPECT_EQ(SnapSegmentsToPlanes(s.in, flat_only, &s.depth, &s.normal, &s.moved), 0);
  EXPECT_EQ(s.depth, before);
  SegmentPlaneOptions no_test = SnapOptions();
  no_test.curvature_ratio = 0;
  EXPECT_GT(SnapSegmentsToPlanes(s.in, no_test, &s.depth, &s.normal, &s.moved), Segment::W * Segment::H / 2);
}

// Through the refinement: a uniform patch the sweeps leave unmatched, whose
// start (the network's depth) scatters by 2 % around it, comes back on its
// plane in unmatched_on_plane (not in depth: it was not matched); where the
// start has no depth, nothing is moved.
TEST(SegmentPlanes, TheRefinementReturnsUnmatchedPixelsMovedOntoTheirPlane) {
  const Views v = MakeViews(PlaneWithUniformPatch);
  const bridge::Mat flat = FlatWindows(v.reference);
  bridge::Mat start = v.gt;
  for (size_t k = 0; k < start.data.size(); ++k) start.data[k] *= static_cast<float>(1 + 0.02 * Scatter(k % 2400));
  for (int r = 0; r < kHeight; ++r) start.At(r, 63) = 0;  // a column without a start
  RefineOptions o = Options(false);
  o.segment_planes = true;
  const RefinedDepth out = RefineDepthMap(v.reference, v.sources, start, {}, 3, 8, o);
  long long region = 0, moved = 0, within = 0, within_start = 0;
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      if (!(flat.At(r, c) > 0)) continue;
      ++region;
      EXPECT_EQ(out.depth.At(r, c), 0.f);
      const float d = out.unmatched_on_plane.At(r, c), truth = v.gt.At(r, c);
      if (c == 63) {
        EXPECT_EQ(d, 0.f);
        continue;
      }
      moved += d > 0;
      within += std::abs(d - truth) <= 0.003f * truth;
      within_start += std::abs(start.At(r, c) - truth) <= 0.003f * truth;
    }
  }
  ASSERT_GT(region, 500);
  EXPECT_GT(moved, 0.9 * region) << moved << " of " << region;
  EXPECT_GT(within, 0.9 * region) << within << " of " << region;
  EXPECT_LT(within_start, 0.3 * region);
  // Off, nothing is moved and no map is returned.
  const RefinedDepth off = RefineDepthMap(v.reference, v.sources, start, {}, 3, 8, Options(false));
  EXPECT_TRUE(off.unmatched_on_plane.data.empty());
}

}  // namespace
}  // namespace wtmvs::model
