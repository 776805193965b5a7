#include "model/losses.h"

#include <ATen/record_function.h>

#include "model/functional/geo_consistency.h"
#include "model/functional/warping.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

torch::Tensor CrossEntropyLoss(const torch::Tensor& prob, const torch::Tensor& hypotheses,
                               const torch::Tensor& gt_depth, const torch::Tensor& mask) {
  // The nearest hypothesis, [B, 1, H, W]: min's index (the first of ties,
  // as argmin's) through a kernel ~8x faster than argmin's over dimension 1
  // on the CPU (13.8 -> 1.6 ms for [1, 8, 256, 320]).
  const torch::Tensor target = std::get<1>((hypotheses - gt_depth.unsqueeze(1)).abs().min(1, /*keepdim=*/true));
  const torch::Tensor log_p = torch::log(prob.gather(1, target).squeeze(1) + 1e-6);
  return -(log_p * mask).sum() / mask.sum().clamp_min(1.0);
}

torch::Tensor GeoLoss(const torch::Tensor& depth, const torch::Tensor& ref_proj, const torch::Tensor& src_projs,
                      const torch::Tensor& src_gt, const torch::Tensor& src_mask, const torch::Tensor& ref_mask,
                      double tau_pixels, double tau_depth, double gamma, GeoPixelSet pixel_set) {
  const torch::Tensor fused =
      FusedGeoLoss(depth, ref_proj, src_projs, src_gt, src_mask, ref_mask, tau_pixels, tau_depth, gamma, pixel_set);
  if (fused.defined()) return fused;
  const int64_t B = depth.size(0), H = depth.size(1), W = depth.size(2), S = src_projs.size(1);
  const torch::Tensor xy = PixelGrid(H, W, depth.options()).expand({B, H * W, 2});
  const torch::Tensor d0 = depth.reshape({B, H * W});
  torch::Tensor total = torch::zeros({}, depth.options());
  for (int64_t s = 0; s < S; ++s) {
    const torch::Tensor src_proj = src_projs.select(1, s);
    torch::Tensor z_src;
    const torch::Tensor xy_src = ProjectPixels(src_proj, ref_proj, xy, d0, &z_src);  // [B, HW, 2]
    const torch::Tensor grid = PixelsToGrid(xy_src, H, W).view({B, H * W, 1, 2});
    const auto sample = [&](const torch::Tensor& map) {
      return F::grid_sample(map.unsqueeze(1), grid,
                            F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(true))
          .view({B, H * W});
    };
    const torch::Tensor d_src = sample(src_gt.select(1, s));
    const torch::Tensor valid_src = sample(src_mask.select(1, s)) > 0.999;
    torch::Tensor z_back;
    const torch::Tensor xy_back = ProjectPixels(ref_proj, src_proj, xy_src, d_src, &z_back);
    const torch::Tensor xi_p = (xy_back - xy).norm(2, -1);                      // [B, HW]
    const torch::Tensor xi_d = (z_back - d0).abs() / d0.abs().clamp_min(1e-6);  // [B, HW]
    const torch::Tensor base = valid_src & (z_src > 1e-6) & (d0 > 0);
    const torch::Tensor in_valid = base & (ref_mask.reshape({B, H * W}) > 0.5);
    const torch::Tensor in_good = base & (xi_p < tau_pixels) & (xi_d < tau_depth);
    const torch::Tensor set = pixel_set == GeoPixelSet::kUnion ? (in_valid | in_good) : (in_valid & in_good);
    const torch::Tensor phi = 2 * torch::sigmoid(xi_p + gamma * xi_d) - 1;
    const torch::Tensor w = set.to(depth.scalar_type());
    // Pixels outside the set may hold garbage (e.g. behind the camera): zero them before summing.
    total = total + torch::where(set, phi, torch::zeros_like(phi)).sum() / w.sum().clamp_min(1.0);
  }
  return total / S;
}

LossTerms WtMvsNetLoss(const WtMvsNetOutput& output, const torch::Tensor& gt_depth, const torch::Tensor& K,
                       const torch::Tensor& E, const LossOptions& options) {
  RECORD_USER_SCOPE("wtmvs::loss");  // a block of its own in LibTorch's profiler (the bench's --trace)
  const int num_stages = static_cast<int>(output.stages.size());
  options.Check(num_stages);
  const int64_t B = gt_depth.size(0), V = gt_depth.size(1), H = gt_depth.size(2), W = gt_depth.size(3);
  TORCH_CHECK(H % 4 == 0 && W % 4 == 0, "WtMvsNetLoss needs H, W multiples of 4");
  LossTerms terms;
  terms.total = torch::zeros({}, gt_depth.options());
  for (int s = 0; s < num_stages; ++s) {
    const int64_t stride = int64_t{1} << (num_stages - 1 - s);
    // Pixel i of the stage map is image pixel stride * i: subsample.
    const torch::Tensor gt = gt_depth.slice(2, 0, H, stride).slice(3, 0, W, stride);  // [B, V, h, w]
    const torch::Tensor mask = (gt > 0).to(gt.scalar_type());
    const StageOutput& stage = output.stages[s];
    const torch::Tensor ce = CrossEntropyLoss(stage.prob, stage.hypotheses, gt.select(1, 0), mask.select(1, 0));
    terms.ce.push_back(ce);
    terms.total = terms.total + options.ce_weight * ce;
    if (options.geo_weight > 0) {
      const torch::Tensor projs =
          ProjectionMatrix(ScaleIntrinsics(K.reshape({B * V, 3, 3}), 1.0 / stride), E.reshape({B * V, 4, 4}))
              .view({B, V, 4, 4});
      const torch::Tensor geo =
          GeoLoss(stage.readout.expected_depth, projs.select(1, 0), projs.slice(1, 1), gt.slice(1, 1),
                  mask.slice(1, 1), mask.select(1, 0), options.geo_tau_pixels[s], options.geo_tau_depth[s],
                  options.geo_gamma, options.geo_pixel_set);
      terms.geo.push_back(geo);
      terms.total = terms.total + options.geo_weight * geo;
    }
  }
  return terms;
}

}  // namespace wtmvs::model
