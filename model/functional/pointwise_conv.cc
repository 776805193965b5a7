#include "model/functional/pointwise_conv.h"

#include <atomic>

#include "model/functional/gemm.h"

namespace wtmvs::model {

namespace {
std::atomic<bool> g_enabled{true};
}  // namespace

void SetPointwiseConv3dAsProduct(bool enabled) { g_enabled.store(enabled); }

bool PointwiseConv3dAsProduct(const torch::Tensor& x, const torch::nn::Conv3dImpl& conv) {
  const auto& w = conv.weight;
  const auto ones = torch::ExpandingArray<3>(1);
  const bool training = torch::GradMode::is_enabled() || conv.is_training();
  return g_enabled.load() && training && x.device().is_cpu() && x.dim() == 5 && x.scalar_type() == torch::kFloat32 &&
         w.size(2) == 1 && w.size(3) == 1 && w.size(4) == 1 && *conv.options.stride() == *ones &&
         conv.options.groups() == 1;
}

torch::Tensor PointwiseConv3d(const torch::Tensor& x, torch::nn::Conv3dImpl& conv) {
  if (!PointwiseConv3dAsProduct(x, conv)) return conv.forward(x);
  const int64_t B = x.size(0), in = x.size(1), out = conv.weight.size(0);
  const torch::Tensor weight = conv.weight.view({out, in});
  torch::Tensor y;
  if (B == 1) {
    const torch::Tensor voxels = x.reshape({in, -1});  // [Cin, DHW]
    y = Gemm(weight, voxels, conv.bias.defined() ? conv.bias.view({out, 1}) : torch::Tensor());
  } else {
    y = torch::matmul(weight, x.reshape({B, in, -1}));  // [B, Cout, DHW]
    if (conv.bias.defined()) y = y + conv.bias.view({1, out, 1});
  }
  return y.view({B, out, x.size(2), x.size(3), x.size(4)});
}

}  // namespace wtmvs::model
