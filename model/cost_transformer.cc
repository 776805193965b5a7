#include "model/cost_transformer.h"

#include "model/functional/block_conv_transpose.h"
#include "model/functional/matmul_precision.h"
#include "model/functional/patch_embedding.h"
#include "model/functional/views.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

namespace {
constexpr int64_t kPatch[3] = {2, 4, 4};
}

CostTransformerImpl::CostTransformerImpl(const CostTransformerOptions& options_) : options(options_) { reset(); }

void CostTransformerImpl::reset() {
  const int64_t G = options.in_channels(), C = options.embed_dim();
  patch_embed = register_module(
      "patch_embed", torch::nn::Conv3d(torch::nn::Conv3dOptions(G + options.extra_channels(), C,
                                                                {kPatch[0], kPatch[1], kPatch[2]})
                                           .stride({kPatch[0], kPatch[1], kPatch[2]})));
  embed_norm = register_module("embed_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  blocks = register_module("blocks", torch::nn::ModuleList());
  merges = register_module("merges", torch::nn::ModuleList());
  ups = register_module("ups", torch::nn::ModuleList());
  fuses = register_module("fuses", torch::nn::ModuleList());
  for (int64_t l = 0; l < options.num_blocks(); ++l) {
    const int64_t dim = C << l, heads = options.num_heads() << l;
    for (bool shifted : {false, true}) {
      blocks->push_back(SwinBlock(SwinBlockOptions(dim, heads, options.window())
                                      .shifted(shifted)
                                      .mlp_ratio(options.mlp_ratio())
                                      .chunk(options.chunk())));
    }
    merges->push_back(PatchMerging(dim));
    ups->push_back(torch::nn::ConvTranspose3d(
        torch::nn::ConvTranspose3dOptions(2 * dim, dim, {1, 2, 2}).stride({1, 2, 2})));
    fuses->push_back(torch::nn::Linear(2 * dim, dim));
  }
  expand = register_module("expand", torch::nn::Linear(C, kPatch[0] * kPatch[1] * kPatch[2] * G));
  prob = register_module("prob", torch::nn::Conv3d(torch::nn::Conv3dOptions(G, 1, 1)));
}

torch::Tensor CostTransformerImpl::forward(const torch::Tensor& volume) {
  const int64_t G = options.in_channels();
  TORCH_CHECK(volume.dim() == 5 && volume.size(1) == G + options.extra_channels(), "CostTransformer expects [B, ",
              G + options.extra_channels(), ", D, H, W], got ", volume.sizes());
  const int64_t D = volume.size(2), H = volume.size(3), W = volume.size(4);
  const int64_t pd = (kPatch[0] - D % kPatch[0]) % kPatch[0], ph = (kPatch[1] - H % kPatch[1]) % kPatch[1],
                pw = (kPatch[2] - W % kPatch[2]) % kPatch[2];
  const torch::Tensor padded =
      pd + ph + pw == 0 ? volume : F::pad(volume, F::PadFuncOptions({0, pw, 0, ph, 0, pd}));
  // [B, C', D', H', W'] -> [B, D', H', W', C']: in training the patches'
  // own product and backward (model/functional/patch_embedding.h).
  torch::Tensor tokens = PatchEmbedding3d(padded, patch_embed->weight, patch_embed->bias);
  if (!tokens.defined()) tokens = patch_embed(padded).permute({0, 2, 3, 4, 1});
  torch::Tensor x = embed_norm(tokens);
  std::vector<torch::Tensor> skips;
  for (int64_t l = 0; l < options.num_blocks(); ++l) {
    x = blocks[2 * l]->as<SwinBlock>()->forward(x);
    x = blocks[2 * l + 1]->as<SwinBlock>()->forward(x);
    skips.push_back(x);
    x = merges[l]->as<PatchMerging>()->forward(x);  // [B, D', H/2, W/2, 2C]
  }
  for (int64_t l = options.num_blocks() - 1; l >= 0; --l) {
    const torch::Tensor& skip = skips[l];
    // [B, D', H/2, W/2, 2C] -> [B, D', H, W, C], channels-last either way (model/functional/block_conv_transpose.h).
    const torch::Tensor up =
        Crop(BlockConvTranspose3d(x, *ups[l]->as<torch::nn::ConvTranspose3d>()), 2, {skip.size(2), skip.size(3)});
    const torch::nn::LinearImpl* fuse = fuses[l]->as<torch::nn::Linear>();
    x = PrecisionLinear(torch::cat({up, skip}, -1), fuse->weight, fuse->bias);  // [B, D', H', W', C]
  }
  return Crop(PatchExpansionLogits(x, expand->weight, expand->bias, prob->weight, prob->bias, G), 1,
              {D, H, W});  // [B, D, H, W]
}

torch::Tensor PatchExpansionLogits(const torch::Tensor& x, const torch::Tensor& expand_weight,
                                   const torch::Tensor& expand_bias, const torch::Tensor& prob_weight,
                                   const torch::Tensor& prob_bias, int64_t groups) {
  // Both maps are linear, so prob(expand(x)) is one Linear C' -> 2*4*4:
  // weight[p] = sum_g prob_weight[g] * expand_weight[p*G + g], and the same
  // for the bias; the [.., 2*4*4*G] expansion is never built.
  const int64_t C = x.size(-1), P = kPatch[0] * kPatch[1] * kPatch[2];
  const torch::Tensor w_prob = prob_weight.reshape({1, groups, 1});                       // [1, G, 1]
  const torch::Tensor weight = (expand_weight.view({P, groups, C}) * w_prob).sum(1);      // [P, C']
  const torch::Tensor bias = (expand_bias.view({P, groups}) * w_prob.squeeze(2)).sum(1) + prob_bias;  // [P]
  const int64_t B = x.size(0), Dp = x.size(1), Hp = x.size(2), Wp = x.size(3);
  // [B, D', H', W', 2, 4, 4] -> [B, 2D', 4H', 4W']
  return PrecisionLinear(x, weight, bias)
      .view({B, Dp, Hp, Wp, kPatch[0], kPatch[1], kPatch[2]})
      .permute({0, 1, 4, 2, 5, 3, 6})
      .reshape({B, Dp * kPatch[0], Hp * kPatch[1], Wp * kPatch[2]});
}

}  // namespace wtmvs::model
