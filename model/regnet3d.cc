#include "model/regnet3d.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

namespace {

torch::nn::Sequential ConvBnReLU3d(int64_t in, int64_t out, int64_t stride = 1) {
  return torch::nn::Sequential(
      torch::nn::Conv3d(torch::nn::Conv3dOptions(in, out, 3).stride(stride).padding(1).bias(false)),
      torch::nn::BatchNorm3d(out), torch::nn::ReLU());
}

torch::nn::Sequential DeconvBnReLU3d(int64_t in, int64_t out) {
  return torch::nn::Sequential(
      torch::nn::ConvTranspose3d(
          torch::nn::ConvTranspose3dOptions(in, out, 3).stride(2).padding(1).output_padding(1).bias(false)),
      torch::nn::BatchNorm3d(out), torch::nn::ReLU());
}

}  // namespace

CostRegNetImpl::CostRegNetImpl(const CostRegNetOptions& options_) : options(options_) {
  const int64_t G = options.in_channels(), b = options.base_channels();
  conv0 = register_module("conv0", ConvBnReLU3d(G, b));
  conv1 = register_module("conv1", ConvBnReLU3d(b, 2 * b, 2));
  conv2 = register_module("conv2", ConvBnReLU3d(2 * b, 2 * b));
  conv3 = register_module("conv3", ConvBnReLU3d(2 * b, 4 * b, 2));
  conv4 = register_module("conv4", ConvBnReLU3d(4 * b, 4 * b));
  conv5 = register_module("conv5", ConvBnReLU3d(4 * b, 8 * b, 2));
  conv6 = register_module("conv6", ConvBnReLU3d(8 * b, 8 * b));
  conv7 = register_module("conv7", DeconvBnReLU3d(8 * b, 4 * b));
  conv9 = register_module("conv9", DeconvBnReLU3d(4 * b, 2 * b));
  conv11 = register_module("conv11", DeconvBnReLU3d(2 * b, b));
  prob = register_module("prob", torch::nn::Conv3d(torch::nn::Conv3dOptions(b, 1, 3).padding(1)));
}

torch::Tensor CostRegNetImpl::forward(const torch::Tensor& volume) {
  const int64_t D = volume.size(2), H = volume.size(3), W = volume.size(4);
  const torch::Tensor x_in =
      F::pad(volume, F::PadFuncOptions({0, (8 - W % 8) % 8, 0, (8 - H % 8) % 8, 0, (8 - D % 8) % 8}));
  const torch::Tensor c0 = conv0->forward(x_in);
  const torch::Tensor c2 = conv2->forward(conv1->forward(c0));
  const torch::Tensor c4 = conv4->forward(conv3->forward(c2));
  torch::Tensor x = conv6->forward(conv5->forward(c4));
  x = c4 + conv7->forward(x);
  x = c2 + conv9->forward(x);
  x = c0 + conv11->forward(x);
  return prob(x).squeeze(1).slice(1, 0, D).slice(2, 0, H).slice(3, 0, W);  // [B, D, H, W]
}

}  // namespace wtmvs::model
