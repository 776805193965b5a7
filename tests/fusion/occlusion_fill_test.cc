#include "fusion/occlusion_fill.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wtmvs::fusion {
namespace {

// A rectified pair: the source 0.2 to the right of the reference, f = 100,
// 96x64 maps; a wall at depth 4 and, in front of it at depth 2, a card over
// x in [-0.2, 0.2], y in [-0.1, 0.1] (reference columns ~38-58, disparity 10
// px against the wall's 5).
constexpr int kWidth = 96, kHeight = 64;
constexpr double kBaseline = 0.2, kWall = 4, kCard = 2;

bridge::MvsCamera Camera(double centre_x) {
  bridge::MvsCamera camera;
  camera.width = kWidth;
  camera.height = kHeight;
  camera.K << 100, 0, 47.5, 0, 100, 31.5, 0, 0, 1;
  camera.t = Eigen::Vector3d(-centre_x, 0, 0);
  return camera;
}

// The scene's depth seen by `camera`.
bridge::Mat RenderDepth(const bridge::MvsCamera& camera) {
  bridge::Mat depth(kWidth, kHeight, 1, 0.f);
  const double centre_x = camera.Center().x();
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const double x = (c - 47.5) / 100 * kCard + centre_x, y = (r - 31.5) / 100 * kCard;
      depth.At(r, c) = static_cast<float>(std::abs(x) <= 0.2 && std::abs(y) <= 0.1 ? kCard : kWall);
    }
  }
  return depth;
}

// The reference's depth with what the source cannot see removed, as a
// geometric filter leaves it: occluded pixels and pixels outside its image.
bridge::Mat Filtered(const bridge::Mat& truth, const bridge::Mat& source_depth, bridge::Mat* removed) {
  bridge::Mat out = truth;
  *removed = bridge::Mat(kWidth, kHeight, 1, 0.f);
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const double d = truth.At(r, c);
      const int sc = static_cast<int>(std::lround(c - 100 * kBaseline / d));
      if (sc < 0 || source_depth.At(r, sc) < d * 0.99) {
        out.At(r, c) = 0;
        removed->At(r, c) = 1;
      }
    }
  }
  return out;
}

struct Pair {
  bridge::MvsCamera ref_camera = Camera(0), src_camera = Camera(kBaseline);
  bridge::Mat truth = RenderDepth(ref_camera), source = RenderDepth(src_camera);
  std::vector<DepthView> Views(const bridge::Mat* source_depth) const {
    return {{&truth, ref_camera}, {source_depth, src_camera}};
  }
};

int Count(const bridge::Mat& m) {
  int n = 0;
  for (float v : m.data) n += v > 0;
  return n;
}

TEST(OcclusionFill, OccludedAndOutOfViewPixelsTakeTheWallsDepth) {
  const Pair pair;
  bridge::Mat removed;
  const bridge::Mat filtered = Filtered(pair.truth, pair.source, &removed);
  // The strip left of the card that the card hides in the source (5 columns),
  // and the 5 (wall) columns at the left border the source does not see.
  ASSERT_GT(Count(removed), 9 * 20);
  size_t filled = 0;
  const bridge::Mat out = FillOccludedPixels(filtered, 0, pair.Views(&pair.source), {1}, OcclusionFillOptions(), &filled);
  EXPECT_EQ(filled, static_cast<size_t>(Count(removed)));
  for (int i = 0; i < kWidth * kHeight; ++i) {
    EXPECT_EQ(out.data[i], pair.truth.data[i]) << "pixel " << i;
  }
}

TEST(OcclusionFill, NothingFilledWhereTheSourceSeesThroughOrHasNoDepth) {
  const Pair pair;
  bridge::Mat removed;
  bridge::Mat filtered = Filtered(pair.truth, pair.source, &removed);
  // A hole in the wall, rows 2-6 and columns 70-80, with the source's depth there
  // beyond the wall (6: the source sees through where the fill would put it), or none.
  for (float far : {6.f, 0.f}) {
    bridge::Mat source = pair.source;
    bridge::Mat holed = filtered;
    for (int r = 2; r <= 6; ++r) {
      for (int c = 60; c <= 80; ++c) source.At(r, c) = far;
      for (int c = 70; c <= 80; ++c) holed.At(r, c) = 0;
    }
    const bridge::Mat out = FillOccludedPixels(holed, 0, pair.Views(&source), {1}, OcclusionFillOptions());
    for (int r = 2; r <= 6; ++r) {
      for (int c = 70; c <= 80; ++c) EXPECT_EQ(out.At(r, c), 0.f) << "far " << far << " row " << r << " col " << c;
    }
    // With the source's true depth there, the same hole takes the wall's depth.
    const bridge::Mat control = FillOccludedPixels(holed, 0, pair.Views(&pair.source), {1}, OcclusionFillOptions());
    EXPECT_EQ(control.At(4, 75), static_cast<float>(kWall));
  }
}

TEST(OcclusionFill, BorderStripsTheSourceSeesWideHolesAndStraysStayEmpty) {
  const Pair pair;
  bridge::Mat removed;
  bridge::Mat filtered = Filtered(pair.truth, pair.source, &removed);
  // The right border's last 6 columns: the source sees them, so the border is no reason.
  for (int r = 0; r < kHeight; ++r) {
    for (int c = kWidth - 6; c < kWidth; ++c) filtered.At(r, c) = 0;
  }
  // A hole 40 columns wide (rows 50-52): beyond max_gap (0.1 x 96 = 10 pixels) on both sides.
  for (int r = 50; r <= 52; ++r) {
    for (int c = 30; c < 70; ++c) filtered.At(r, c) = 0;
  }
  const bridge::Mat out = FillOccludedPixels(filtered, 0, pair.Views(&pair.source), {1}, OcclusionFillOptions());
  for (int r = 0; r < kHeight; ++r) {
    for (int c = kWidth - 6; c < kWidth; ++c) EXPECT_EQ(out.At(r, c), 0.f) << r << " " << c;
  }
  for (int c = 41; c < 59; ++c) EXPECT_EQ(out.At(51, c), 0.f) << c;  // > 10 pixels from both ends
  OcclusionFillOptions wide;
  wide.max_gap = 0.5;
  EXPECT_EQ(FillOccludedPixels(filtered, 0, pair.Views(&pair.source), {1}, wide).At(51, 50), static_cast<float>(kWall));
  // Stray kept pixels in the wide hole (every fourth, at the wall's depth) anchor nothing: runs shorter than min_run.
  bridge::Mat strays = filtered;
  for (int c = 32; c < 70; c += 4) strays.At(51, c) = static_cast<float>(kWall);
  const bridge::Mat around_strays = FillOccludedPixels(strays, 0, pair.Views(&pair.source), {1}, OcclusionFillOptions());
  for (int c = 41; c < 59; ++c) EXPECT_EQ(around_strays.At(51, c), strays.At(51, c)) << c;
  OcclusionFillOptions single;
  single.min_run = 1;  // with every kept pixel an anchor, the strays' gaps are filled
  EXPECT_EQ(FillOccludedPixels(strays, 0, pair.Views(&pair.source), {1}, single).At(51, 50), static_cast<float>(kWall));
  OcclusionFillOptions bad;
  bad.max_gap = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = OcclusionFillOptions();
  bad.min_run = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  EXPECT_THROW(FillOccludedPixels(bridge::Mat(10, 10, 1, 0.f), 0, pair.Views(&pair.source), {1}, wide),
               std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::fusion
