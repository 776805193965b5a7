#include "model/functional/warped_correlation.h"

#include <gtest/gtest.h>

#include "model/functional/cpu_features.h"
#include "model/functional/warping.h"
#include "model/wtmvsnet.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// Restores the process-wide switch however a test ends.
struct FusedSwitch {
  explicit FusedSwitch(bool on) { SetFusedWarpCorrelation(on); }
  ~FusedSwitch() { SetFusedWarpCorrelation(true); }
};
struct VectorisedSwitch {
  explicit VectorisedSwitch(bool on) { SetVectorisedWarpCorrelation(on); }
  ~VectorisedSwitch() { SetVectorisedWarpCorrelation(true); }
};

// A rotated and translated source camera; hypotheses from behind the source
// camera to far away, so that some points fall outside its image.
struct Case {
  torch::Tensor ref, src, ref_proj, src_proj, depth;
};

Case MakeCase(int64_t C, int64_t D, int64_t H, int64_t W, int64_t Hs, int64_t Ws) {
  torch::manual_seed(3);
  Case c;
  c.ref = torch::randn({1, C, H, W});
  c.src = torch::randn({1, C, Hs, Ws});
  const torch::Tensor K = torch::tensor({0.9 * W, 0.0, W / 2.0, 0.0, 0.9 * W, H / 2.0, 0.0, 0.0, 1.0}).view({1, 3, 3});
  const torch::Tensor Ks = torch::tensor({0.9 * Ws, 0.0, Ws / 2.0, 0.0, 0.9 * Ws, Hs / 2.0, 0.0, 0.0, 1.0}).view({1, 3, 3});
  const double a = -0.35;  // ~20 degrees about y, turned back towards the scene
  torch::Tensor E = torch::eye(4).unsqueeze(0);
  E[0][0][0] = std::cos(a);
  E[0][0][2] = -std::sin(a);
  E[0][2][0] = std::sin(a);
  E[0][2][2] = std::cos(a);
  E[0][0][3] = -1.2;
  E[0][2][3] = 0.3;
  c.ref_proj = ProjectionMatrix(K.to(torch::kFloat32), torch::eye(4).unsqueeze(0));
  c.src_proj = ProjectionMatrix(Ks.to(torch::kFloat32), E.to(torch::kFloat32));
  c.depth = InitialHypotheses(torch::tensor({0.2f}), torch::tensor({12.f}), D, H, W, DepthSampling::kInverse);
  c.depth = c.depth + 0.05 * torch::rand({1, D, H, W});  // per-pixel hypotheses, as later stages have
  return c;
}

TEST(WarpedGroupCorrelation, FusedKernelEqualsWarpThenCorrelate) {
  torch::NoGradGuard no_grad;
  for (const auto& [C, G] : {std::pair<int64_t, int64_t>{8, 8}, {16, 8}, {32, 4}}) {
    const Case c = MakeCase(C, 11, 23, 37, 29, 31);
    ASSERT_TRUE(UsesFusedWarpCorrelation(c.ref, c.src));
    torch::Tensor valid_fused, valid_ref;
    const torch::Tensor fused = WarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, G, &valid_fused);
    torch::Tensor reference;
    {
      FusedSwitch off(false);
      ASSERT_FALSE(UsesFusedWarpCorrelation(c.ref, c.src));
      reference = WarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, G, &valid_ref);
    }
    ASSERT_EQ(fused.sizes(), torch::IntArrayRef({1, G, 11, 23, 37}));
    EXPECT_TRUE(torch::equal(valid_fused, valid_ref));
    const double frac_valid = valid_ref.mean().item<double>();
    EXPECT_GT(frac_valid, 0.1);  // both inside and outside the source image are covered
    EXPECT_LT(frac_valid, 0.9);
    const double scale = reference.abs().max().item<double>();
    EXPECT_LT((fused - reference).abs().max().item<double>(), 1e-4 * scale) << "C " << C << " G " << G;
    EXPECT_TRUE(torch::isfinite(fused).all().item<bool>());
  }
}

// The AVX2 rows (eight pixels at a time) against the portable rows: the same
// bits, for every channel width they take, rows of 37 pixels (a tail of 5),
// taps inside, on the border of and outside the source, both sinks.
TEST(WarpedGroupCorrelation, VectorisedRowsGiveBitwiseTheSameVolumes) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the portable rows run";
  torch::NoGradGuard no_grad;
  for (const int64_t C : {8, 16, 32}) {
    const int64_t G = 8, D = 9, H = 13, W = 37;
    const Case c = MakeCase(C, D, H, W, 15, 33);
    torch::manual_seed(11);
    const torch::Tensor weight = torch::rand({1, 1, H, W}) * torch::rand({1, 1, H, W}).gt(0.2);
    torch::Tensor valid[2], corr[2], numerator[2], denominator[2];
    for (const bool vectorised : {false, true}) {
      VectorisedSwitch simd(vectorised);
      corr[vectorised] = WarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, G, &valid[vectorised]);
      for (const bool weighted : {true, false}) {  // the second source adds to the first one's sums
        ASSERT_TRUE(AccumulateWarpedGroupCorrelation(c.ref, weighted ? c.src : c.src.flip(3), c.src_proj, c.ref_proj,
                                                     c.depth, G, weighted ? weight : torch::Tensor(),
                                                     &numerator[vectorised], &denominator[vectorised]));
      }
    }
    EXPECT_TRUE(torch::equal(corr[0], corr[1])) << "C " << C << ": max difference "
                                                << (corr[0] - corr[1]).abs().max().item<double>();
    EXPECT_TRUE(torch::equal(valid[0], valid[1])) << C;
    EXPECT_TRUE(torch::equal(numerator[0], numerator[1])) << C;
    EXPECT_TRUE(torch::equal(denominator[0], denominator[1])) << C;
    const double frac_valid = valid[0].mean().item<double>();
    EXPECT_GT(frac_valid, 0.1) << C;  // inside and outside the source
    EXPECT_LT(frac_valid, 0.9) << C;
    EXPECT_GT(corr[0].abs().sum().item<double>(), 0) << C;
  }
}

TEST(WarpedGroupCorrelation, TrainingKeepsTheDifferentiablePath) {
  const Case c = MakeCase(8, 4, 9, 11, 9, 11);
  const torch::Tensor src = c.src.clone().requires_grad_(true);
  EXPECT_FALSE(UsesFusedWarpCorrelation(c.ref, src));
  WarpedGroupCorrelation(c.ref, src, c.src_proj, c.ref_proj, c.depth, 4).sum().backward();
  ASSERT_TRUE(src.grad().defined());
  EXPECT_GT(src.grad().abs().sum().item<double>(), 0);
}

// Under autograd the fused kernel and its backward give the unfused path's
// volume, valid flag and gradients of both feature maps (border taps and
// points outside the source included).
TEST(WarpedGroupCorrelation, FusedBackwardGivesTheUnfusedGradients) {
  for (const auto& [C, G] : {std::pair<int64_t, int64_t>{8, 8}, {16, 8}, {32, 4}}) {
    const int64_t D = 5, H = 13, W = 17;
    const Case c = MakeCase(C, D, H, W, 15, 19);
    torch::manual_seed(5);
    const torch::Tensor grad_out = torch::randn({1, G, D, H, W});
    auto run = [&](bool fused) {
      FusedSwitch on(fused);
      const torch::Tensor ref = c.ref.clone().requires_grad_(true), src = c.src.clone().requires_grad_(true);
      EXPECT_EQ(UsesFusedWarpCorrelationBackward(ref, src, c.depth), fused);
      torch::Tensor valid;
      const torch::Tensor out = WarpedGroupCorrelation(ref, src, c.src_proj, c.ref_proj, c.depth, G, &valid);
      (out * grad_out).sum().backward();
      return std::vector<torch::Tensor>{out.detach(), ref.grad(), src.grad(), valid};
    };
    const std::vector<torch::Tensor> fused = run(true), reference = run(false);
    for (size_t k = 0; k < 3; ++k) {
      ASSERT_TRUE(fused[k].defined()) << C << " " << k;
      ASSERT_EQ(fused[k].sizes(), reference[k].sizes()) << C << " " << k;
      const double scale = reference[k].abs().max().item<double>();
      EXPECT_GT(scale, 0) << C << " " << k;
      EXPECT_LT((fused[k] - reference[k]).abs().max().item<double>(), 1e-5 * scale) << C << " " << k;
    }
    EXPECT_TRUE(torch::equal(fused[3], reference[3])) << C;
    const double frac_valid = reference[3].mean().item<double>();
    EXPECT_GT(frac_valid, 0.1) << C;  // inside and outside the source
    EXPECT_LT(frac_valid, 0.9) << C;
  }
}

// Depths that need a gradient keep the differentiable definition.
TEST(WarpedGroupCorrelation, DepthWithAGradientKeepsTheDefinition) {
  const Case c = MakeCase(8, 4, 9, 11, 9, 11);
  const torch::Tensor src = c.src.clone().requires_grad_(true), depth = c.depth.clone().requires_grad_(true);
  EXPECT_FALSE(UsesFusedWarpCorrelationBackward(c.ref, src, depth));
  WarpedGroupCorrelation(c.ref, src, c.src_proj, c.ref_proj, depth, 4).sum().backward();
  ASSERT_TRUE(depth.grad().defined());
  EXPECT_GT(depth.grad().abs().sum().item<double>(), 0);
}

TEST(AccumulateWarpedGroupCorrelation, EqualsTheWeightedSumOfSeparateVolumes) {
  torch::NoGradGuard no_grad;
  const int64_t C = 16, G = 8, D = 7, H = 19, W = 23;
  const Case a = MakeCase(C, D, H, W, 21, 25);
  torch::manual_seed(8);
  const torch::Tensor src_b = torch::randn({1, C, 17, 29});
  const torch::Tensor weight_a = torch::rand({1, 1, H, W}), weight_b = torch::rand({1, 1, H, W});
  for (const bool with_weights : {true, false}) {
    torch::Tensor numerator, denominator;
    ASSERT_TRUE(AccumulateWarpedGroupCorrelation(a.ref, a.src, a.src_proj, a.ref_proj, a.depth, G,
                                                 with_weights ? weight_a : torch::Tensor(), &numerator,
                                                 &denominator));
    ASSERT_TRUE(AccumulateWarpedGroupCorrelation(a.ref, src_b, a.src_proj, a.ref_proj, a.depth, G,
                                                 with_weights ? weight_b : torch::Tensor(), &numerator,
                                                 &denominator));
    // The same sums from the separate volumes (what CostVolume did before).
    torch::Tensor valid_a, valid_b;
    const torch::Tensor corr_a = WarpedGroupCorrelation(a.ref, a.src, a.src_proj, a.ref_proj, a.depth, G, &valid_a);
    const torch::Tensor corr_b = WarpedGroupCorrelation(a.ref, src_b, a.src_proj, a.ref_proj, a.depth, G, &valid_b);
    const torch::Tensor w_a = (with_weights ? weight_a.unsqueeze(2) : torch::ones({1, 1, 1, 1, 1})) * valid_a.unsqueeze(1);
    const torch::Tensor w_b = (with_weights ? weight_b.unsqueeze(2) : torch::ones({1, 1, 1, 1, 1})) * valid_b.unsqueeze(1);
    const torch::Tensor expected_num = corr_a * w_a + corr_b * w_b, expected_den = w_a + w_b;
    ASSERT_EQ(numerator.sizes(), expected_num.sizes());
    ASSERT_EQ(denominator.sizes(), expected_den.sizes());
    const double scale = expected_num.abs().max().item<double>();
    EXPECT_LT((numerator - expected_num).abs().max().item<double>(), 1e-5 * scale) << with_weights;
    EXPECT_LT((denominator - expected_den).abs().max().item<double>(), 1e-6) << with_weights;
    EXPECT_GT(expected_den.gt(0).to(torch::kFloat32).mean().item<double>(), 0.1);
  }
}

TEST(AccumulateWarpedGroupCorrelation, DeclinesWhereTheFusedKernelDoesNot) {
  const Case c = MakeCase(8, 4, 9, 11, 9, 11);
  torch::Tensor numerator, denominator;
  {
    torch::NoGradGuard no_grad;
    FusedSwitch off(false);
    EXPECT_FALSE(AccumulateWarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, 4, {}, &numerator,
                                                  &denominator));
  }
  // Autograd on: the differentiable path is the caller's.
  EXPECT_FALSE(AccumulateWarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, 4, {}, &numerator,
                                                &denominator));
  EXPECT_FALSE(numerator.defined());
  EXPECT_FALSE(denominator.defined());
}

// Under autograd the mean of two sources and its gradients (reference, both
// sources, both view weights) equal the separate volumes' weighted mean's in
// double (the view weights' gradient sums differences c - mean over the
// depths: with one valid source they cancel to a few ulps of c), for each
// channel width the kernel specialises and a runtime one, with the AVX2 rows
// and with the portable ones.
TEST(WarpedCorrelationMean, GradientsEqualTheSeparateVolumes) {
  for (const bool vectorised : {true, false})
  for (const bool channels_last : {false, true})  // the mean's gradient as the patch embedding's backward gives it
  for (const auto& [C, G] : {std::pair<int64_t, int64_t>{8, 8}, {16, 8}, {32, 8}, {12, 4}}) {
    VectorisedSwitch rows(vectorised);
    const int64_t D = 6, H = 13, W = 17;
    const Case a = MakeCase(C, D, H, W, 15, 19);
    torch::manual_seed(11);
    const torch::Tensor src_b = torch::randn({1, C, 11, 21});
    const torch::Tensor weight_a = torch::rand({1, 1, H, W}), weight_b = torch::rand({1, 1, H, W});
    const torch::Tensor grad_out = torch::randn({1, G, D, H, W});
    for (const bool with_weights : {true, false}) {
      auto run = [&](bool fused) {
        const auto dtype = fused ? torch::kFloat32 : torch::kFloat64;
        auto leaf = [&](const torch::Tensor& t) { return t.to(dtype).detach().requires_grad_(true); };
        const torch::Tensor ref = leaf(a.ref);
        const std::vector<torch::Tensor> srcs = {leaf(a.src), leaf(src_b)};
        const std::vector<torch::Tensor> weights = {leaf(weight_a), leaf(weight_b)};
        const std::vector<torch::Tensor> projs = {a.src_proj.to(dtype), a.src_proj.to(dtype)};
        const torch::Tensor ref_proj = a.ref_proj.to(dtype), depth = a.depth.to(dtype);
        torch::Tensor mean;
        if (fused) {
          mean = WarpedCorrelationMean(ref, srcs, projs, ref_proj, depth, G,
                                       with_weights ? weights : std::vector<torch::Tensor>(), 1e-5);
        } else {  // what CostVolume computes without the kernel's sums (double: the unfused path)
          EXPECT_FALSE(WarpedCorrelationMean(ref, srcs, projs, ref_proj, depth, G, weights, 1e-5).defined());
          torch::Tensor numerator, denominator;
          for (size_t i = 0; i < srcs.size(); ++i) {
            torch::Tensor valid;
            const torch::Tensor corr = WarpedGroupCorrelation(ref, srcs[i], projs[i], ref_proj, depth, G, &valid);
            const torch::Tensor w = (with_weights ? weights[i].unsqueeze(2) : torch::ones({1, 1, 1, 1, 1}, dtype)) *
                                    valid.unsqueeze(1);
            numerator = numerator.defined() ? numerator + corr * w : corr * w;
            denominator = denominator.defined() ? denominator + w : w;
          }
          mean = numerator / (denominator + 1e-5);
        }
        EXPECT_TRUE(mean.defined());
        const torch::Tensor g = grad_out.to(dtype);
        mean.backward(channels_last ? g.contiguous(at::MemoryFormat::ChannelsLast3d) : g);
        std::vector<torch::Tensor> got = {mean.detach(), ref.grad(), srcs[0].grad(), srcs[1].grad()};
        if (with_weights) got.insert(got.end(), {weights[0].grad(), weights[1].grad()});
        for (torch::Tensor& t : got) t = t.to(torch::kFloat64);
        return got;
      };
      const std::vector<torch::Tensor> fused = run(true), reference = run(false);
      ASSERT_EQ(fused.size(), reference.size());
      for (size_t k = 0; k < fused.size(); ++k) {
        ASSERT_TRUE(fused[k].defined()) << C << " " << with_weights << " " << k;
        ASSERT_EQ(fused[k].sizes(), reference[k].sizes()) << C << " " << k;
        const double scale = reference[k].abs().max().item<double>();
        EXPECT_GT(scale, 0) << C << " " << with_weights << " " << k;
        EXPECT_LT((fused[k] - reference[k]).abs().max().item<double>(), 1e-5 * scale)
            << "C " << C << " weights " << with_weights << " output " << k << " vectorised " << vectorised
            << " channels-last " << channels_last;
      }
    }
  }
}

// The network's depth with the fused kernel equals the unfused path's.
TEST(WarpedGroupCorrelation, NetworkDepthUnchanged) {
  const WtMvsNetOutput fused = testing::TinyNetworkOutput();
  WtMvsNetOutput reference;
  {
    FusedSwitch off(false);
    reference = testing::TinyNetworkOutput();
  }
  const torch::Tensor rel = (fused.depth - reference.depth).abs() / reference.depth;
  EXPECT_LT(rel.max().item<double>(), 1e-4);
  EXPECT_LT((fused.stages[0].prob - reference.stages[0].prob).abs().max().item<double>(), 1e-4);
  // The fused view aggregation alone (the kernel on for both).
  SetFusedViewAggregation(false);
  const WtMvsNetOutput separate = testing::TinyNetworkOutput();
  SetFusedViewAggregation(true);
  const torch::Tensor rel_aggregation = (fused.depth - separate.depth).abs() / separate.depth;
  EXPECT_LT(rel_aggregation.max().item<double>(), 1e-4);
  EXPECT_LT((fused.stages[2].prob - separate.stages[2].prob).abs().max().item<double>(), 1e-4);
}

// A training step's gradients with the fused kernel and its backward equal
// the unfused path's (the tiny network's training loss, every parameter).
TEST(WarpedGroupCorrelation, NetworkGradientsUnchanged) {
  const std::vector<torch::Tensor> fused = testing::TinyNetworkGradients();
  std::vector<torch::Tensor> reference;
  {
    FusedSwitch off(false);
    reference = testing::TinyNetworkGradients();
  }
  std::string why;
  EXPECT_TRUE(testing::GradientsAgree(fused, reference, 1e-4, &why)) << why;
}

}  // namespace
}  // namespace wtmvs::model
