#include "model/adapt/photometric_loss.h"

#include "model/functional/warping.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

namespace {

torch::Tensor Mean3x3(const torch::Tensor& x) {
  const torch::Tensor padded = F::pad(x, F::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReflect));
  return F::avg_pool2d(padded, F::AvgPool2dFuncOptions(3).stride(1));
}

// The source image `src` [B, 3, H, W] seen from the reference at `depth`
// [B, H, W]; *valid receives [B, H, W] (inside the source, in front of it).
torch::Tensor WarpSourceImage(const torch::Tensor& src, const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                              const torch::Tensor& depth, torch::Tensor* valid) {
  torch::Tensor plane_valid;
  const torch::Tensor warped = HomographyWarp(src, src_proj, ref_proj, depth.unsqueeze(1), &plane_valid);
  *valid = plane_valid.squeeze(1);
  return warped.squeeze(2);  // [B, 3, 1, H, W] -> [B, 3, H, W]
}

}  // namespace

torch::Tensor Ssim(const torch::Tensor& x, const torch::Tensor& y) {
  constexpr double kC1 = 0.01 * 0.01, kC2 = 0.03 * 0.03;
  const torch::Tensor mu_x = Mean3x3(x), mu_y = Mean3x3(y);
  const torch::Tensor sigma_x = Mean3x3(x * x) - mu_x * mu_x;
  const torch::Tensor sigma_y = Mean3x3(y * y) - mu_y * mu_y;
  const torch::Tensor sigma_xy = Mean3x3(x * y) - mu_x * mu_y;
  return ((2 * mu_x * mu_y + kC1) * (2 * sigma_xy + kC2)) /
         ((mu_x * mu_x + mu_y * mu_y + kC1) * (sigma_x + sigma_y + kC2));
}

PhotometricTerms PhotometricLoss(const torch::Tensor& depth, const torch::Tensor& images, const torch::Tensor& K,
                                 const torch::Tensor& E) {
  const int64_t V = images.size(1);
  TORCH_CHECK(V >= 2, "PhotometricLoss needs a reference and at least one source, got ", V, " views");
  const torch::Tensor ref = images.select(1, 0);  // [B, 3, H, W]
  const torch::Tensor ref_proj = ProjectionMatrix(K.select(1, 0), E.select(1, 0));
  std::vector<torch::Tensor> errors, valids;
  for (int64_t v = 1; v < V; ++v) {
    torch::Tensor valid;
    const torch::Tensor warped = WarpSourceImage(images.select(1, v), ProjectionMatrix(K.select(1, v), E.select(1, v)),
                                                 ref_proj, depth, &valid);
    const torch::Tensor dssim = ((1 - Ssim(ref, warped)) / 2).clamp(0, 1);
    const torch::Tensor l1 = (ref - warped).abs();
    errors.push_back((0.85 * dssim + 0.15 * l1).mean(1));  // [B, H, W]
    valids.push_back(valid);
  }
  const torch::Tensor error = torch::stack(errors, 1);  // [B, S, H, W]
  const torch::Tensor valid = torch::stack(valids, 1) > 0.5;
  // Sources that do not see a pixel cannot be its minimum.
  constexpr double kUnseen = 1e3;
  const torch::Tensor best = std::get<0>(torch::where(valid, error, torch::full_like(error, kUnseen)).min(1));
  PhotometricTerms terms;
  terms.seen = valid.any(1).to(error.scalar_type());
  terms.error = best * terms.seen;
  terms.loss = terms.error.sum() / terms.seen.sum().clamp_min(1);
  return terms;
}

torch::Tensor EdgeAwareSmoothness(const torch::Tensor& depth, const torch::Tensor& image) {
  const torch::Tensor d = depth / depth.mean({1, 2}, /*keepdim=*/true).clamp_min(1e-6);  // [B, H, W]
  const torch::Tensor dx = (d.slice(2, 1) - d.slice(2, 0, -1)).abs();
  const torch::Tensor dy = (d.slice(1, 1) - d.slice(1, 0, -1)).abs();
  const torch::Tensor ix = (image.slice(3, 1) - image.slice(3, 0, -1)).abs().mean(1);
  const torch::Tensor iy = (image.slice(2, 1) - image.slice(2, 0, -1)).abs().mean(1);
  return (dx * torch::exp(-ix)).mean() + (dy * torch::exp(-iy)).mean();
}

}  // namespace wtmvs::model
