#include "model/functional/block_conv_transpose.h"

#include <atomic>

#include "model/functional/conv_options.h"
#include "model/functional/gemm.h"

namespace wtmvs::model {

namespace {
std::atomic<bool> g_enabled{true};
}  // namespace

void SetBlockConvTranspose3dAsProduct(bool enabled) { g_enabled.store(enabled); }

bool BlockConvTranspose3dAsProduct(const torch::Tensor& x, const torch::nn::ConvTranspose3dImpl& conv) {
  const auto& o = conv.options;
  const auto zeros = torch::ExpandingArray<3>(0), ones = torch::ExpandingArray<3>(1);
  const bool training = torch::GradMode::is_enabled() || conv.is_training();
  const torch::ExpandingArray<3>* padding = PaddingSizes<3>(o.padding());
  const bool blocks = *o.stride() == *o.kernel_size() && *o.output_padding() == *zeros && *o.dilation() == *ones &&
                      o.groups() == 1 && padding != nullptr && **padding == *zeros;
  return g_enabled.load() && training && blocks && x.device().is_cpu() && x.dim() == 5 &&
         x.scalar_type() == torch::kFloat32;
}

torch::Tensor BlockConvTranspose3d(const torch::Tensor& x, torch::nn::ConvTranspose3dImpl& conv) {
  if (!BlockConvTranspose3dAsProduct(x, conv)) {
    return conv.forward(x.permute({0, 4, 1, 2, 3})).permute({0, 2, 3, 4, 1});
  }
  const int64_t B = x.size(0), D = x.size(1), H = x.size(2), W = x.size(3), in = x.size(4);
  const torch::Tensor& w = conv.weight;  // [Cin, Cout, kd, kh, kw]
  const int64_t out = w.size(1), kd = w.size(2), kh = w.size(3), kw = w.size(4), block = kd * kh * kw;
  const torch::Tensor weight = w.permute({0, 2, 3, 4, 1}).reshape({in, block * out});  // [Cin, (kd, kh, kw, Cout)]
  const torch::Tensor voxels = x.reshape({-1, in});                                    // [B D H W, Cin]
  const torch::Tensor y = Gemm(voxels, weight, conv.bias.defined() ? conv.bias.repeat({block}) : torch::Tensor());
  // [B, D, H, W, kd, kh, kw, Cout] -> [B, D, kd, H, kh, W, kw, Cout]
  return y.view({B, D, H, W, kd, kh, kw, out})
      .permute({0, 1, 4, 2, 5, 3, 6, 7})
      .reshape({B, D * kd, H * kh, W * kw, out});
}

}  // namespace wtmvs::model
