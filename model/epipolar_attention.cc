#include "model/epipolar_attention.h"

#include "model/functional/warping.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

torch::Tensor ReferenceWindowCentres(int64_t height, int64_t width, int64_t window,
                                     const torch::TensorOptions& options) {
  const int64_t nh = (height + window - 1) / window, nw = (width + window - 1) / window;
  const double half = (window - 1) / 2.0;
  const torch::Tensor ys = torch::arange(nh, options).mul(window).add(half).view({nh, 1}).expand({nh, nw});
  const torch::Tensor xs = torch::arange(nw, options).mul(window).add(half).view({1, nw}).expand({nh, nw});
  return torch::stack({xs, ys}, -1).reshape({nh * nw, 2});
}

torch::Tensor EpipolarWindowCentres(const torch::Tensor& depth, const torch::Tensor& ref_proj,
                                    const torch::Tensor& src_proj, int64_t window) {
  const int64_t B = depth.size(0), H = depth.size(1), W = depth.size(2);
  const torch::Tensor centres = ReferenceWindowCentres(H, W, window, depth.options());  // [M, 2]
  const int64_t M = centres.size(0);
  // Depth at each centre (bilinear; centres of windows in the padding clamp to the border).
  const torch::Tensor grid = PixelsToGrid(centres, H, W).view({1, 1, M, 2}).expand({B, 1, M, 2});
  const torch::Tensor d =
      F::grid_sample(depth.unsqueeze(1), grid,
                     F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kBorder).align_corners(true))
          .view({B, M});
  return ProjectPixels(src_proj, ref_proj, centres.unsqueeze(0).expand({B, M, 2}), d);  // [B, M, 2]
}

EpipolarInterAttentionImpl::EpipolarInterAttentionImpl(const EpipolarAttentionOptions& options_)
    : options(options_) {
  reset();
}

void EpipolarInterAttentionImpl::reset() {
  const int64_t C = options.dim(), w = options.window();
  norm_q = register_module("norm_q", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  norm_kv = register_module("norm_kv", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  attn = register_module(
      "attn", WindowAttention(WindowAttentionOptions(C, options.num_heads(), {1, w, w}).chunk(options.chunk())));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  const int64_t hidden = static_cast<int64_t>(C * options.mlp_ratio());
  fc1 = register_module("fc1", torch::nn::Linear(C, hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, C));
}

torch::Tensor EpipolarInterAttentionImpl::forward(const torch::Tensor& ref, const torch::Tensor& src,
                                                  const torch::Tensor& ref_proj, const torch::Tensor& src_proj,
                                                  const torch::Tensor& depth) {
  const int64_t B = ref.size(0), C = ref.size(1), H = ref.size(2), W = ref.size(3);
  const int64_t w = options.window(), N = w * w;
  const int64_t ph = (w - H % w) % w, pw = (w - W % w) % w;

  // Reference windows (keys/values): [B * M, N, C].
  const torch::Tensor ref_padded = F::pad(ref, F::PadFuncOptions({0, pw, 0, ph}));
  const torch::Tensor kv = WindowPartition(ref_padded.permute({0, 2, 3, 1}).unsqueeze(1), {1, w, w});
  const int64_t M = kv.size(0) / B;

  // Source windows (queries) around the warped centres: [B, M, N, 2] pixels.
  const torch::Tensor centres = EpipolarWindowCentres(depth, ref_proj, src_proj, w);  // [B, M, 2]
  const torch::Tensor offsets = PixelGrid(w, w, ref.options()).view({1, 1, N, 2}) - (w - 1) / 2.0;
  const torch::Tensor positions = centres.unsqueeze(2) + offsets;
  const torch::Tensor grid = PixelsToGrid(positions, H, W).view({B, M * N, 1, 2});
  const torch::Tensor q =
      F::grid_sample(src, grid,
                     F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(true))
          .view({B, C, M, N})
          .permute({0, 2, 3, 1})
          .reshape({B * M, N, C});

  torch::Tensor y = q + attn->forward(norm_q(q), Window3{1, w, w}, torch::Tensor(), norm_kv(kv));
  y = AddMlp(y, norm2, fc1, fc2);  // [B * M, N, C]

  // Write back around the rounded centres, averaging overlaps.
  const torch::Tensor start = torch::round(centres - (w - 1) / 2.0).to(torch::kInt64);  // [B, M, 2]
  const torch::Tensor cells = start.unsqueeze(2) + PixelGrid(w, w, start.options()).view({1, 1, N, 2});
  const torch::Tensor xs = cells.select(-1, 0), ys = cells.select(-1, 1);  // [B, M, N]
  const torch::Tensor inside = (xs >= 0) & (xs < W) & (ys >= 0) & (ys < H);
  const torch::Tensor batch = torch::arange(B, start.options()).view({B, 1, 1});
  const int64_t dummy = B * H * W;
  const torch::Tensor flat =
      torch::where(inside, batch * H * W + ys * W + xs, torch::full_like(xs, dummy)).view({-1});
  const torch::Tensor sums = torch::zeros({dummy + 1, C}, src.options()).index_add(0, flat, y.reshape({-1, C}));
  const torch::Tensor counts =
      torch::zeros({dummy + 1}, src.options()).index_add(0, flat, torch::ones({flat.size(0)}, src.options()));
  const torch::Tensor mean = (sums.slice(0, 0, dummy) / counts.slice(0, 0, dummy).clamp_min(1).unsqueeze(1))
                                 .view({B, H, W, C})
                                 .permute({0, 3, 1, 2});
  const torch::Tensor covered = (counts.slice(0, 0, dummy) > 0).view({B, 1, H, W});
  return torch::where(covered, mean, src);
}

WetImpl::WetImpl(const WetOptions& options_) : options(options_) { reset(); }

void WetImpl::reset() {
  intra = register_module("intra", torch::nn::ModuleList());
  inter = register_module("inter", torch::nn::ModuleList());
  const int64_t w = options.window();
  for (int64_t b = 0; b < options.num_blocks(); ++b) {
    for (bool shifted : {false, true}) {
      intra->push_back(SwinBlock(SwinBlockOptions(options.dim(), options.num_heads(), {1, w, w})
                                     .shifted(shifted)
                                     .mlp_ratio(options.mlp_ratio())
                                     .chunk(options.chunk())));
    }
    inter->push_back(EpipolarInterAttention(EpipolarAttentionOptions(options.dim(), options.num_heads(), w)
                                                .mlp_ratio(options.mlp_ratio())
                                                .chunk(options.chunk())));
  }
}

torch::Tensor WetImpl::forward(const torch::Tensor& features, const torch::Tensor& projs,
                               const torch::Tensor& depth) {
  const int64_t B = features.size(0), V = features.size(1), C = features.size(2), H = features.size(3),
                W = features.size(4);
  // [B * V, 1, H, W, C] for the intra blocks.
  torch::Tensor x = features.reshape({B * V, C, H, W}).permute({0, 2, 3, 1}).unsqueeze(1);
  for (int64_t b = 0; b < options.num_blocks(); ++b) {
    x = intra[2 * b]->as<SwinBlock>()->forward(x);
    x = intra[2 * b + 1]->as<SwinBlock>()->forward(x);
    torch::Tensor views = x.squeeze(1).permute({0, 3, 1, 2}).reshape({B, V, C, H, W});
    std::vector<torch::Tensor> updated = {views.select(1, 0)};
    for (int64_t v = 1; v < V; ++v) {
      updated.push_back(inter[b]->as<EpipolarInterAttention>()->forward(
          views.select(1, 0), views.select(1, v), projs.select(1, 0), projs.select(1, v), depth));
    }
    x = torch::stack(updated, 1).reshape({B * V, C, H, W}).permute({0, 2, 3, 1}).unsqueeze(1);
  }
  return x.squeeze(1).permute({0, 3, 1, 2}).reshape({B, V, C, H, W});
}

}  // namespace wtmvs::model
