#include "model/regnet3d.h"

#include "model/functional/batch_norm_relu.h"
#include "model/functional/pointwise_conv.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

ConvBnReLU3dImpl::ConvBnReLU3dImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride, bool deconv) {
  if (deconv) {
    conv = torch::nn::AnyModule(torch::nn::ConvTranspose3d(
        torch::nn::ConvTranspose3dOptions(in, out, kernel).stride(stride).padding(kernel / 2).output_padding(stride - 1).bias(false)));
  } else {
    conv = torch::nn::AnyModule(
        torch::nn::Conv3d(torch::nn::Conv3dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(false)));
  }
  register_module("conv", conv.ptr());
  bn = register_module("bn", torch::nn::BatchNorm3d(out));
}

torch::Tensor ConvBnReLU3dImpl::forward(const torch::Tensor& x) {
  if (auto* conv3d = dynamic_cast<torch::nn::Conv3dImpl*>(conv.ptr().get())) {
    return BatchNormReLU(PointwiseConv3d(x, *conv3d), *bn);  // the convolution itself unless its kernel is 1
  }
  return BatchNormReLU(conv.forward(x), *bn);
}

CostRegNetImpl::CostRegNetImpl(const CostRegNetOptions& options_) : options(options_) {
  const int64_t G = options.in_channels(), b = options.base_channels();
  conv0 = register_module("conv0", ConvBnReLU3d(G, b, 3, 1));
  conv1 = register_module("conv1", ConvBnReLU3d(b, 2 * b, 3, 2));
  conv2 = register_module("conv2", ConvBnReLU3d(2 * b, 2 * b, 3, 1));
  conv3 = register_module("conv3", ConvBnReLU3d(2 * b, 4 * b, 3, 2));
  conv4 = register_module("conv4", ConvBnReLU3d(4 * b, 4 * b, 3, 1));
  conv5 = register_module("conv5", ConvBnReLU3d(4 * b, 8 * b, 3, 2));
  conv6 = register_module("conv6", ConvBnReLU3d(8 * b, 8 * b, 3, 1));
  conv7 = register_module("conv7", ConvBnReLU3d(8 * b, 4 * b, 3, 2, /*deconv=*/true));
  conv9 = register_module("conv9", ConvBnReLU3d(4 * b, 2 * b, 3, 2, /*deconv=*/true));
  conv11 = register_module("conv11", ConvBnReLU3d(2 * b, b, 3, 2, /*deconv=*/true));
  prob = register_module("prob", torch::nn::Conv3d(torch::nn::Conv3dOptions(b, 1, 3).padding(1)));
}

torch::Tensor CostRegNetImpl::forward(const torch::Tensor& volume) {
  const int64_t D = volume.size(2), H = volume.size(3), W = volume.size(4);
  const torch::Tensor x_in =
      F::pad(volume, F::PadFuncOptions({0, (8 - W % 8) % 8, 0, (8 - H % 8) % 8, 0, (8 - D % 8) % 8}));
  const torch::Tensor c0 = conv0(x_in);
  const torch::Tensor c2 = conv2(conv1(c0));
  const torch::Tensor c4 = conv4(conv3(c2));
  torch::Tensor x = conv6(conv5(c4));
  x = c4 + conv7(x);
  x = c2 + conv9(x);
  x = c0 + conv11(x);
  return prob(x).squeeze(1).slice(1, 0, D).slice(2, 0, H).slice(3, 0, W);  // [B, D, H, W]
}

}  // namespace wtmvs::model
