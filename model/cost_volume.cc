#include "model/cost_volume.h"

#include "model/functional/pointwise_conv.h"
#include "model/functional/views.h"
#include "model/functional/warped_correlation.h"
#include "model/functional/warping.h"
#include "model/patch_ncc.h"

namespace wtmvs::model {

namespace {

// acc += x * w; in place at inference (no temporaries), out of place under autograd.
void Accumulate(torch::Tensor& acc, const torch::Tensor& x, const torch::Tensor& w) {
  if (!acc.defined()) {
    acc = x * w;
  } else if (!torch::GradMode::is_enabled()) {
    acc.addcmul_(x, w);
  } else {
    acc = acc + x * w;
  }
}

}  // namespace

PixelwiseNetImpl::PixelwiseNetImpl(int64_t groups) {
  conv0 = register_module("conv0", ConvBnReLU3d(groups, 16, 1, 1));
  conv1 = register_module("conv1", ConvBnReLU3d(16, 8, 1, 1));
  conv2 = register_module("conv2", torch::nn::Conv3d(torch::nn::Conv3dOptions(8, 1, 1)));
}

torch::Tensor PixelwiseNetImpl::forward(const torch::Tensor& correlation) {
  // Every layer is per voxel, so at inference the depths go a few at a time
  // (a running maximum): the 16- and 8-channel volumes exist for those only.
  // Not in training mode, even without autograd (training's pass A): batch
  // norm then normalises by the statistics of what it is given, and a chunk's
  // are not the volume's (and each chunk would update the running ones).
  const int64_t D = correlation.size(2), step = is_training() || torch::GradMode::is_enabled() ? D : 8;
  torch::Tensor best;  // [B, H, W]
  for (int64_t d = 0; d < D; d += step) {
    const torch::Tensor x = conv1(conv0(SliceOrSelf(correlation, 2, d, std::min(D, d + step))));
    const torch::Tensor m = std::get<0>(torch::sigmoid(PointwiseConv3d(x, *conv2)).squeeze(1).max(1));
    best = best.defined() ? torch::maximum(best, m) : m;
  }
  return best.unsqueeze(1);  // [B, 1, H, W]
}

CostVolumeImpl::CostVolumeImpl(const CostVolumeOptions& options_) : options(options_) {
  if (options.use_view_weights()) pixelwise = register_module("pixelwise", PixelwiseNet(options.groups()));
}

torch::Tensor CostVolumeImpl::forward(const torch::Tensor& ref, const std::vector<torch::Tensor>& srcs,
                                      const torch::Tensor& ref_proj, const std::vector<torch::Tensor>& src_projs,
                                      const torch::Tensor& hypotheses, std::vector<torch::Tensor>* view_weights,
                                      const torch::Tensor& ref_grey, const std::vector<torch::Tensor>& src_greys) {
  TORCH_CHECK(!srcs.empty() && srcs.size() == src_projs.size(), "CostVolume needs matching sources and cameras");
  const bool with_ncc = options.ncc_window() > 0;
  TORCH_CHECK(!with_ncc || (ref_grey.defined() && src_greys.size() == srcs.size()),
              "CostVolume with the NCC channel needs the grey reference and one grey image per source");
  const bool compute_weights = view_weights->empty();
  // Stage 1 needs each source's correlation for PixelwiseNet; later stages
  // (and the network without view weights) only need the weighted sums.
  const bool needs_correlation = (options.use_view_weights() && compute_weights) || with_ncc;
  if (!needs_correlation) {  // one pass a source, no per-source volume (inference and training)
    const torch::Tensor mean =
        WarpedCorrelationMean(ref, srcs, src_projs, ref_proj, hypotheses, options.groups(),
                              options.use_view_weights() ? *view_weights : std::vector<torch::Tensor>(), 1e-5);
    if (mean.defined()) return mean;
  }
  torch::Tensor numerator, ncc_numerator, denominator;
  for (size_t i = 0; i < srcs.size(); ++i) {
    torch::Tensor valid;
    const torch::Tensor corr =
        WarpedGroupCorrelation(ref, srcs[i], src_projs[i], ref_proj, hypotheses, options.groups(), &valid);  // [B, G, D, H, W]
    torch::Tensor weight;
    if (options.use_view_weights()) {
      if (compute_weights) view_weights->push_back(pixelwise(corr));
      weight = (*view_weights)[i].unsqueeze(2) * valid.unsqueeze(1);  // [B, 1, D, H, W]
    } else {
      weight = valid.unsqueeze(1);
    }
    torch::Tensor ncc;
    if (with_ncc) {
      const torch::Tensor grey = HomographyWarp(src_greys[i], src_projs[i], ref_proj, hypotheses);
      ncc = PatchNcc(ref_grey, grey, options.ncc_window());  // [B, 1, D, H, W]
    }
    Accumulate(numerator, corr, weight);
    if (with_ncc) Accumulate(ncc_numerator, ncc, weight);
    denominator = denominator.defined() ? denominator + weight : weight;
  }
  const torch::Tensor norm = denominator + 1e-5;
  // At inference the mean is taken in place: one [B, G, D, H, W] volume fewer.
  if (!with_ncc) return torch::GradMode::is_enabled() ? numerator / norm : numerator.div_(norm);
  return torch::cat({numerator / norm, ncc_numerator / norm}, 1);
}

}  // namespace wtmvs::model
