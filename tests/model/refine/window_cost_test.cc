#include "model/refine/window_cost.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

// A smooth random grey image (sums of sines) in [0, 1].
std::vector<float> TexturedImage(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> f(0.05, 0.6), phase(0, 6.3);
  double fx[4], fy[4], ph[4];
  for (int k = 0; k < 4; ++k) fx[k] = f(rng), fy[k] = f(rng), ph[k] = phase(rng);
  std::vector<float> img(static_cast<size_t>(width) * height);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      double v = 0;
      for (int k = 0; k < 4; ++k) v += std::sin(fx[k] * c + fy[k] * r + ph[k]);
      img[static_cast<size_t>(r) * width + c] = static_cast<float>(0.5 + 0.12 * v);
    }
  }
  return img;
}

// The definition, in double: bilinear samples clamped to the image, the
// zero-mean NCC of the raw reference window against them (weighted by
// `weights`, one per tap in the layout's order, where given).
double DirectCost(const std::vector<float>& ref, int rw, int rh, const std::vector<float>& src, int sw, int sh,
                  const double h[9], int cx, int cy, int radius, int step, const std::vector<float>& weights = {}) {
  auto sample = [&](double u, double v) {
    u = std::clamp(u, 0.0, sw - 1.0), v = std::clamp(v, 0.0, sh - 1.0);
    const int x0 = std::min(static_cast<int>(u), sw - 2), y0 = std::min(static_cast<int>(v), sh - 2);
    const double a = u - x0, b = v - y0;
    auto at = [&](int x, int y) { return static_cast<double>(src[static_cast<size_t>(y) * sw + x]); };
    return (1 - b) * ((1 - a) * at(x0, y0) + a * at(x0 + 1, y0)) + b * ((1 - a) * at(x0, y0 + 1) + a * at(x0 + 1, y0 + 1));
  };
  const int reach = radius / step * step;
  std::vector<double> rv, sv;
  for (int dy = -reach; dy <= reach; dy += step) {
    for (int dx = -reach; dx <= reach; dx += step) {
      const int r = std::clamp(cy + dy, 0, rh - 1), c = std::clamp(cx + dx, 0, rw - 1);
      rv.push_back(ref[static_cast<size_t>(r) * rw + c]);
      const double x = cx + dx, y = cy + dy;
      const double z = h[6] * x + h[7] * y + h[8];
      sv.push_back(sample((h[0] * x + h[1] * y + h[2]) / z, (h[3] * x + h[4] * y + h[5]) / z));
    }
  }
  std::vector<double> w(rv.size(), 1.0);
  for (size_t k = 0; k < weights.size() && k < w.size(); ++k) w[k] = weights[k];
  double n = 0;
  for (double x : w) n += x;
  double mr = 0, ms = 0;
  for (size_t k = 0; k < rv.size(); ++k) mr += w[k] * rv[k] / n, ms += w[k] * sv[k] / n;
  double cov = 0, vr = 0, vs = 0;
  for (size_t k = 0; k < rv.size(); ++k) {
    cov += w[k] * (rv[k] - mr) * (sv[k] - ms);
    vr += w[k] * (rv[k] - mr) * (rv[k] - mr);
    vs += w[k] * (sv[k] - ms) * (sv[k] - ms);
  }
  return 1.0 - std::clamp(cov / std::sqrt(vr * vs), -1.0, 1.0);
}

// The reference window as WindowCost takes it.
std::vector<float> NormalisedTaps(const WindowLayout& layout, const std::vector<float>& ref, int rw, int rh, int cx,
                                  int cy) {
  std::vector<double> v(layout.num_padded, 0.0);
  double mean = 0, sq = 0;
  for (int k = 0; k < layout.num_taps; ++k) {
    const int r = std::clamp(cy + static_cast<int>(layout.dy[k]), 0, rh - 1);
    const int c = std::clamp(cx + static_cast<int>(layout.dx[k]), 0, rw - 1);
    v[k] = ref[static_cast<size_t>(r) * rw + c];
    mean += v[k] / layout.num_taps;
  }
  for (int k = 0; k < layout.num_taps; ++k) sq += (v[k] - mean) * (v[k] - mean) / layout.num_taps;
  std::vector<float> taps(layout.num_padded, 0.f);
  for (int k = 0; k < layout.num_taps; ++k) taps[k] = static_cast<float>((v[k] - mean) / std::sqrt(sq));
  return taps;
}

// The weighted taps WindowCost takes with `weights` ([num_padded], 0 in the padding).
std::vector<float> WeightedTaps(const WindowLayout& layout, const std::vector<float>& weights, const std::vector<float>& ref,
                                int rw, int rh, int cx, int cy) {
  std::vector<double> v(layout.num_padded, 0.0);
  double sw = 0, mean = 0, sq = 0;
  for (int k = 0; k < layout.num_taps; ++k) {
    const int r = std::clamp(cy + static_cast<int>(layout.dy[k]), 0, rh - 1);
    const int c = std::clamp(cx + static_cast<int>(layout.dx[k]), 0, rw - 1);
    v[k] = ref[static_cast<size_t>(r) * rw + c];
    sw += weights[k];
    mean += weights[k] * v[k];
  }
  mean /= sw;
  for (int k = 0; k < layout.num_taps; ++k) sq += weights[k] * (v[k] - mean) * (v[k] - mean) / sw;
  std::vector<float> taps(layout.num_padded, 0.f);
  for (int k = 0; k < layout.num_taps; ++k) taps[k] = static_cast<float>(weights[k] * (v[k] - mean) / std::sqrt(sq));
  return taps;
}

TEST(WindowLayoutTest, TapsArePaddedWithZeroWeight) {
  const WindowLayout dense(3, 1), sparse(4, 2), odd(5, 2);
  EXPECT_EQ(dense.num_taps, 49);
  EXPECT_EQ(dense.num_padded, 56);
  EXPECT_EQ(sparse.num_taps, 25);
  EXPECT_EQ(sparse.reach, 4);
  EXPECT_EQ(odd.reach, 4);  // every second pixel up to 4 of radius 5
  EXPECT_EQ(odd.num_taps, 25);
  for (const WindowLayout* l : {&dense, &sparse, &odd}) {
    EXPECT_EQ(l->num_padded % 8, 0);
    float w = 0;
    for (int k = 0; k < l->num_padded; ++k) w += l->weight[k];
    EXPECT_EQ(w, static_cast<float>(l->num_taps));
  }
}

// Random homographies near a real plane-induced one (a small rotation and
// shift, perspective terms), windows near the borders included: the kernel
// agrees with the definition.
TEST(WindowCostTest, MatchesTheDefinitionInDouble) {
  const int rw = 96, rh = 80, sw = 90, sh = 84;
  const std::vector<float> ref = TexturedImage(rw, rh, 1), src = TexturedImage(sw, sh, 2);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> small(-0.05, 0.05), shift(-6, 6), persp(-4e-4, 4e-4);
  std::uniform_int_distribution<int> col(0, rw - 1), row(0, rh - 1);
  int compared = 0;
  for (const auto& [radius, step] : {std::pair{3, 1}, std::pair{4, 2}, std::pair{1, 1}}) {
    const WindowLayout layout(radius, step);
    for (int trial = 0; trial < 300; ++trial) {
      const double h[9] = {1 + small(rng), small(rng), shift(rng), small(rng), 1 + small(rng), shift(rng),
                           persp(rng), persp(rng), 1 + small(rng)};
      const int cx = col(rng), cy = row(rng);
      const double z = h[6] * cx + h[7] * cy + h[8];
      const double u = (h[0] * cx + h[1] * cy + h[2]) / z, v = (h[3] * cx + h[4] * cy + h[5]) / z;
      const std::vector<float> taps = NormalisedTaps(layout, ref, rw, rh, cx, cy);
      const float cost = WindowCost(layout, taps.data(), {src.data(), sw, sh}, h, cx, cy, 0.f);
      if (!(u >= 0 && u <= sw - 1 && v >= 0 && v <= sh - 1)) {
        EXPECT_EQ(cost, kNoMatchCost) << "centre outside the source at " << u << ", " << v;
        continue;
      }
      EXPECT_NEAR(cost, DirectCost(ref, rw, rh, src, sw, sh, h, cx, cy, radius, step), 2e-4)
          << "radius " << radius << " step " << step << " at " << cx << ", " << cy;
      ++compared;
    }
  }
  EXPECT_GT(compared, 500);
}

// Per-tap weights (COLMAP's bilateral NCC): the kernel agrees with the
// weighted definition; weights all 1 give the plain cost.
TEST(WindowCostTest, WeightedMatchesTheWeightedDefinition) {
  const int rw = 96, rh = 80, sw = 90, sh = 84;
  const std::vector<float> ref = TexturedImage(rw, rh, 5), src = TexturedImage(sw, sh, 6);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> small(-0.05, 0.05), shift(-6, 6), weight(0.01, 1);
  std::uniform_int_distribution<int> col(8, sw - 9), row(8, rh - 9);  // centres inside the source
  const WindowLayout layout(3, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const double h[9] = {1 + small(rng), small(rng), shift(rng), small(rng), 1 + small(rng), shift(rng), 0, 0, 1};
    const int cx = col(rng), cy = row(rng);
    std::vector<float> w(layout.num_padded, 0.f);
    float total = 0;
    for (int k = 0; k < layout.num_taps; ++k) total += w[k] = static_cast<float>(weight(rng));
    const std::vector<float> taps = WeightedTaps(layout, w, ref, rw, rh, cx, cy);
    const float cost = WindowCost(layout, taps.data(), {src.data(), sw, sh}, h, cx, cy, 0.f, w.data(), total);
    ASSERT_NEAR(cost, DirectCost(ref, rw, rh, src, sw, sh, h, cx, cy, 3, 1, w), 2e-4) << "at " << cx << ", " << cy;
    const std::vector<float> ones = layout.weight;
    const std::vector<float> plain = NormalisedTaps(layout, ref, rw, rh, cx, cy);
    ASSERT_NEAR(WindowCost(layout, plain.data(), {src.data(), sw, sh}, h, cx, cy, 0.f, ones.data(), layout.num_taps),
                WindowCost(layout, plain.data(), {src.data(), sw, sh}, h, cx, cy, 0.f), 1e-6);
  }
}

// The image's 2x2 blocks (the AVX2 path where the CPU has it) give bitwise
// the portable loop's costs, plain and weighted, windows over the borders
// and samples clamped to them included.
TEST(WindowCostTest, QuadsGiveBitwiseTheSameCost) {
  const int rw = 96, rh = 80, sw = 90, sh = 84;
  const std::vector<float> ref = TexturedImage(rw, rh, 9), src = TexturedImage(sw, sh, 10);
  const std::vector<float> quads = BilinearQuads(src.data(), sw, sh);
  ASSERT_EQ(quads.size(), 4u * sw * sh);
  EXPECT_EQ(quads[4 * (2 * sw + 3) + 3], src[3 * sw + 4]);  // (2, 3)'s block ends at (3, 4)
  const GreyImage plain_source{src.data(), sw, sh}, quad_source{src.data(), sw, sh, quads.data()};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> small(-0.08, 0.08), shift(-12, 12), persp(-6e-4, 6e-4), weight(0.01, 1);
  std::uniform_int_distribution<int> col(0, rw - 1), row(0, rh - 1);
  int matched = 0;
  for (const auto& [radius, step] : {std::pair{3, 1}, std::pair{4, 2}, std::pair{5, 1}}) {
    const WindowLayout layout(radius, step);
    std::vector<float> w(layout.num_padded, 0.f);
    float total = 0;
    for (int k = 0; k < layout.num_taps; ++k) total += w[k] = static_cast<float>(weight(rng));
    for (int trial = 0; trial < 400; ++trial) {
      const double h[9] = {1 + small(rng), small(rng), shift(rng), small(rng), 1 + small(rng), shift(rng),
                           persp(rng), persp(rng), 1 + small(rng)};
      const int cx = col(rng), cy = row(rng);
      const std::vector<float> taps = NormalisedTaps(layout, ref, rw, rh, cx, cy);
      const float plain = WindowCost(layout, taps.data(), plain_source, h, cx, cy, 0.f);
      ASSERT_EQ(WindowCost(layout, taps.data(), quad_source, h, cx, cy, 0.f), plain) << "at " << cx << ", " << cy;
      const std::vector<float> weighted = WeightedTaps(layout, w, ref, rw, rh, cx, cy);
      ASSERT_EQ(WindowCost(layout, weighted.data(), quad_source, h, cx, cy, 0.f, w.data(), total),
                WindowCost(layout, weighted.data(), plain_source, h, cx, cy, 0.f, w.data(), total));
      matched += plain < kNoMatchCost;
    }
  }
  EXPECT_GT(matched, 800);  // most windows are compared through the sampling, not the early exits
}

// The identity homography of the image onto itself: cost 0; onto its
// negative: 2 - and the same at any affine change of brightness.
TEST(WindowCostTest, IsZeroOnItselfAndInvariantToGainAndOffset) {
  const int w = 64, h = 48;
  const std::vector<float> img = TexturedImage(w, h, 3);
  std::vector<float> brighter(img.size()), negative(img.size());
  for (size_t k = 0; k < img.size(); ++k) brighter[k] = 0.1f + 0.7f * img[k], negative[k] = 1.f - img[k];
  const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const WindowLayout layout(3, 1);
  for (int cy : {0, 20, 47}) {
    for (int cx : {0, 31, 63}) {
      const std::vector<float> taps = NormalisedTaps(layout, img, w, h, cx, cy);
      EXPECT_NEAR(WindowCost(layout, taps.data(), {img.data(), w, h}, identity, cx, cy, 0.f), 0.f, 1e-4);
      EXPECT_NEAR(WindowCost(layout, taps.data(), {brighter.data(), w, h}, identity, cx, cy, 0.f), 0.f, 1e-4);
      EXPECT_NEAR(WindowCost(layout, taps.data(), {negative.data(), w, h}, identity, cx, cy, 0.f), 2.f, 1e-4);
    }
  }
}

TEST(WindowCostTest, NoMatchBehindTheCameraOrOnAFlatSource) {
  const int w = 64, h = 48;
  const std::vector<float> img = TexturedImage(w, h, 4), flat(img.size(), 0.5f);
  const WindowLayout layout(3, 1);
  const std::vector<float> taps = NormalisedTaps(layout, img, w, h, 30, 20);
  const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_EQ(WindowCost(layout, taps.data(), {flat.data(), w, h}, identity, 30, 20, 1e-6f), kNoMatchCost);
  EXPECT_LT(WindowCost(layout, taps.data(), {img.data(), w, h}, identity, 30, 20, 1e-6f), 0.01f);
  // z = 1 - (x - 28) / 2: the centre in front, the window's right side behind.
  const double tilted[9] = {1, 0, 0, 0, 1, 0, -0.5, 0, 15};
  EXPECT_EQ(WindowCost(layout, taps.data(), {img.data(), w, h}, tilted, 30, 20, 0.f), kNoMatchCost);
  const double mirrored[9] = {-1, 0, 0, 0, -1, 0, 0, 0, -1};  // z < 0 everywhere
  EXPECT_EQ(WindowCost(layout, taps.data(), {img.data(), w, h}, mirrored, 30, 20, 0.f), kNoMatchCost);
}

}  // namespace
}  // namespace wtmvs::model
