#include "model/cost_volume.h"

#include "model/functional/warping.h"

namespace wtmvs::model {

torch::Tensor GroupWiseCorrelation(const torch::Tensor& ref, const torch::Tensor& warped, int64_t groups) {
  const int64_t B = warped.size(0), C = warped.size(1), D = warped.size(2), H = warped.size(3), W = warped.size(4);
  TORCH_CHECK(C % groups == 0, "GroupWiseCorrelation: ", groups, " groups do not divide ", C, " channels");
  return (warped * ref.unsqueeze(2)).view({B, groups, C / groups, D, H, W}).mean(2);
}

PixelwiseNetImpl::PixelwiseNetImpl(int64_t groups) {
  conv0 = register_module("conv0", ConvBnReLU3d(groups, 16, 1, 1));
  conv1 = register_module("conv1", ConvBnReLU3d(16, 8, 1, 1));
  conv2 = register_module("conv2", torch::nn::Conv3d(torch::nn::Conv3dOptions(8, 1, 1)));
}

torch::Tensor PixelwiseNetImpl::forward(const torch::Tensor& correlation) {
  const torch::Tensor x = conv1(conv0(correlation));
  return std::get<0>(torch::sigmoid(conv2(x)).squeeze(1).max(1)).unsqueeze(1);  // [B, 1, H, W]
}

CostVolumeImpl::CostVolumeImpl(const CostVolumeOptions& options_) : options(options_) {
  if (options.use_view_weights()) pixelwise = register_module("pixelwise", PixelwiseNet(options.groups()));
}

torch::Tensor CostVolumeImpl::forward(const torch::Tensor& ref, const std::vector<torch::Tensor>& srcs,
                                      const torch::Tensor& ref_proj, const std::vector<torch::Tensor>& src_projs,
                                      const torch::Tensor& hypotheses, std::vector<torch::Tensor>* view_weights) {
  TORCH_CHECK(!srcs.empty() && srcs.size() == src_projs.size(), "CostVolume needs matching sources and cameras");
  const bool compute_weights = view_weights->empty();
  torch::Tensor numerator, denominator;
  for (size_t i = 0; i < srcs.size(); ++i) {
    torch::Tensor valid;
    const torch::Tensor warped = HomographyWarp(srcs[i], src_projs[i], ref_proj, hypotheses, &valid);
    const torch::Tensor corr = GroupWiseCorrelation(ref, warped, options.groups());  // [B, G, D, H, W]
    torch::Tensor weight;
    if (options.use_view_weights()) {
      if (compute_weights) view_weights->push_back(pixelwise(corr));
      weight = (*view_weights)[i].unsqueeze(2) * valid.unsqueeze(1);  // [B, 1, D, H, W]
    } else {
      weight = valid.unsqueeze(1);
    }
    const torch::Tensor term = corr * weight;
    numerator = numerator.defined() ? numerator + term : term;
    denominator = denominator.defined() ? denominator + weight : weight;
  }
  return numerator / (denominator + 1e-5);
}

}  // namespace wtmvs::model
