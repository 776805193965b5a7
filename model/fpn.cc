#include "model/fpn.h"

#include "model/functional/batch_norm_relu.h"
#include "model/functional/channels_last_conv.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

ConvBnReLU2dImpl::ConvBnReLU2dImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride) {
  conv = register_module(
      "conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(false)));
  bn = register_module("bn", torch::nn::BatchNorm2d(out));
}

torch::Tensor ConvBnReLU2dImpl::forward(const torch::Tensor& x) { return BatchNormReLU(ChannelsLastConv2d(x, *conv), *bn); }

FeatureNetImpl::FeatureNetImpl(const FeatureNetOptions& options_) : options(options_) { reset(); }

void FeatureNetImpl::reset() {
  const int64_t b = options.base_channels();
  conv0 = register_module("conv0", torch::nn::Sequential(ConvBnReLU2d(3, b), ConvBnReLU2d(b, b)));
  conv1 = register_module("conv1", torch::nn::Sequential(ConvBnReLU2d(b, 2 * b, 5, 2), ConvBnReLU2d(2 * b, 2 * b),
                                                         ConvBnReLU2d(2 * b, 2 * b)));
  conv2 = register_module("conv2", torch::nn::Sequential(ConvBnReLU2d(2 * b, 4 * b, 5, 2),
                                                         ConvBnReLU2d(4 * b, 4 * b), ConvBnReLU2d(4 * b, 4 * b)));
  auto conv = [](int64_t in, int64_t out, int64_t k) {
    return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k).padding(k / 2).bias(k == 1));
  };
  out1 = register_module("out1", conv(4 * b, 4 * b, 1));
  inner1 = register_module("inner1", conv(2 * b, 4 * b, 1));
  inner2 = register_module("inner2", conv(b, 4 * b, 1));
  out2 = register_module("out2", conv(4 * b, 2 * b, 3));
  out3 = register_module("out3", conv(4 * b, b, 3));
}

std::vector<torch::Tensor> FeatureNetImpl::forward(const torch::Tensor& images) {
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3, "FeatureNet expects [B, 3, H, W], got ", images.sizes());
  TORCH_CHECK(images.size(2) % 4 == 0 && images.size(3) % 4 == 0, "FeatureNet needs H, W multiples of 4");
  const int64_t B = images.size(0);
  if (torch::GradMode::is_enabled()) return ExtractFeatures(images.contiguous(torch::MemoryFormat::ChannelsLast));
  if (is_training() || B == 1) return ExtractFeatures(images);
  // Inference: one image at a time into the batch's outputs, so that only one
  // image's full-resolution activations (4b channels) are alive at once (not
  // in training mode: batch norm's statistics are the batch's).
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < B; ++i) {
    const std::vector<torch::Tensor> one = ExtractFeatures(images.slice(0, i, i + 1));
    if (out.empty()) {
      for (const torch::Tensor& f : one) out.push_back(torch::empty({B, f.size(1), f.size(2), f.size(3)}, f.options()));
    }
    for (size_t s = 0; s < one.size(); ++s) out[s].slice(0, i, i + 1).copy_(one[s]);
  }
  return out;
}

std::vector<torch::Tensor> FeatureNetImpl::ExtractFeatures(const torch::Tensor& images) {
  const torch::Tensor c0 = conv0->forward(images);  // [B, b, H, W]
  const torch::Tensor c1 = conv1->forward(c0);      // [B, 2b, H/2, W/2]
  const torch::Tensor c2 = conv2->forward(c1);      // [B, 4b, H/4, W/4]
  auto up = [](const torch::Tensor& x) {
    return F::interpolate(x, F::InterpolateFuncOptions().scale_factor(std::vector<double>{2, 2}).mode(torch::kNearest));
  };
  // The lateral sums are added into the 1x1 convolutions' fresh outputs (which
  // their backward does not need), one full-size buffer fewer each.
  torch::Tensor intra = c2;
  const torch::Tensor f1 = ChannelsLastConv2d(intra, *out1);  // [B, 4b, H/4, W/4]
  intra = ChannelsLastConv2d(c1, *inner1).add_(up(intra));
  const torch::Tensor f2 = ChannelsLastConv2d(intra, *out2);  // [B, 2b, H/2, W/2]
  intra = ChannelsLastConv2d(c0, *inner2).add_(up(intra));
  const torch::Tensor f3 = ChannelsLastConv2d(intra, *out3);  // [B, b, H, W]
  return {f1, f2, f3};
}

}  // namespace wtmvs::model
