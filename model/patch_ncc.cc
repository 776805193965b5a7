#include "model/patch_ncc.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

torch::Tensor GreyAtScale(const torch::Tensor& images, int64_t factor) {
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3, "GreyAtScale expects [N, 3, H, W], got ", images.sizes());
  const torch::Tensor grey = images.mean(1, /*keepdim=*/true);  // [N, 1, H, W]
  if (factor == 1) return grey;
  return F::avg_pool2d(grey, F::AvgPool2dFuncOptions(factor).stride(factor));
}

torch::Tensor PatchNcc(const torch::Tensor& ref, const torch::Tensor& warped, int64_t window) {
  TORCH_CHECK(window >= 3 && window % 2 == 1, "PatchNcc: window must be odd and >= 3, got ", window);
  TORCH_CHECK(ref.dim() == 4 && warped.dim() == 5 && ref.size(1) == 1 && warped.size(1) == 1,
              "PatchNcc expects ref [B, 1, H, W] and warped [B, 1, D, H, W], got ", ref.sizes(), " and ",
              warped.sizes());
  auto box = [window](const torch::Tensor& x) {  // [B, 1, D, H, W], mean over the window (border-clipped)
    return F::avg_pool3d(x, F::AvgPool3dFuncOptions({1, window, window})
                                .stride(1)
                                .padding({0, window / 2, window / 2})
                                .count_include_pad(false));
  };
  const torch::Tensor r = ref.unsqueeze(2);  // [B, 1, 1, H, W]
  const torch::Tensor mean_r = box(r), mean_w = box(warped);
  const torch::Tensor var_r = (box(r * r) - mean_r * mean_r).clamp_min(0);
  const torch::Tensor var_w = (box(warped * warped) - mean_w * mean_w).clamp_min(0);
  const torch::Tensor cov = box(warped * r) - mean_w * mean_r;
  const double floor = kNccMinStd * kNccMinStd;
  return cov / torch::sqrt((var_r + floor) * (var_w + floor));
}

}  // namespace wtmvs::model
