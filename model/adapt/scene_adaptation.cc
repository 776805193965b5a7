#include "model/adapt/scene_adaptation.h"

#include <chrono>
#include <random>

#include "model/adapt/photometric_loss.h"
#include "model/functional/warping.h"
#include "model/losses.h"
// After the LibTorch headers: glog's LOG must win over c10's (docs/building.md).
#include <glog/logging.h>

namespace wtmvs::model {

namespace F = torch::nn::functional;

namespace {

// The same window of every view ([1, V, 3, H, W]) and the principal points
// moved with it.
AdaptSample RandomCrop(const AdaptSample& s, int height, int width, std::mt19937* rng) {
  const int64_t H = s.images.size(3), W = s.images.size(4);
  const int64_t h = std::min<int64_t>(height, H - H % 32), w = std::min<int64_t>(width, W - W % 32);
  const int64_t y0 = static_cast<int64_t>((*rng)() % (H - h + 1)), x0 = static_cast<int64_t>((*rng)() % (W - w + 1));
  AdaptSample out = s;
  out.images = s.images.slice(3, y0, y0 + h).slice(4, x0, x0 + w).contiguous();
  out.K = s.K.clone();
  out.K.select(2, 0).select(2, 2).sub_(static_cast<double>(x0));  // cx
  out.K.select(2, 1).select(2, 2).sub_(static_cast<double>(y0));  // cy
  if (s.labels.defined()) out.labels = s.labels.slice(1, y0, y0 + h).slice(2, x0, x0 + w).contiguous();
  return out;
}

}  // namespace

torch::Tensor SelfSupervisedLoss(const WtMvsNetOutput& out, const torch::Tensor& images, const torch::Tensor& K,
                                 const torch::Tensor& E, const AdaptOptions& options) {
  const int64_t B = images.size(0), V = images.size(1), H = images.size(3), W = images.size(4);
  TORCH_CHECK(H % 4 == 0 && W % 4 == 0, "SelfSupervisedLoss: the images must be multiples of 4, got ", W, "x", H);
  torch::Tensor total = torch::zeros({}, images.options());
  for (size_t s = 0; s < out.stages.size() && s < options.stage_weights.size(); ++s) {
    if (options.stage_weights[s] == 0) continue;
    const torch::Tensor& depth = out.stages[s].readout.expected_depth;  // [B, h, w]
    const int64_t h = depth.size(1), w = depth.size(2);
    torch::Tensor stage_images = images, stage_K = K;
    if (h != H || w != W) {
      stage_images = F::interpolate(images.view({B * V, 3, H, W}),
                                    F::InterpolateFuncOptions()
                                        .size(std::vector<int64_t>{h, w})
                                        .mode(torch::kBilinear)
                                        .align_corners(false))
                         .view({B, V, 3, h, w});
      stage_K = ScaleIntrinsics(K.view({B * V, 3, 3}), static_cast<double>(w) / W).view({B, V, 3, 3});
    }
    const PhotometricTerms photo = PhotometricLoss(depth, stage_images, stage_K, E);
    const torch::Tensor smooth = EdgeAwareSmoothness(depth, stage_images.select(1, 0));
    total = total + options.stage_weights[s] * (photo.loss + options.smoothness_weight * smooth);
  }
  return total;
}

torch::Tensor PseudoLabelLoss(const WtMvsNetOutput& out, const torch::Tensor& labels, const AdaptOptions& options) {
  LossOptions ce_only;
  ce_only.ce_weight = 1.0;
  ce_only.geo_weight = 0.0;
  // Without the Geo term the cameras are not read: none are passed.
  const LossTerms terms = WtMvsNetLoss(out, labels.unsqueeze(1), torch::Tensor(), torch::Tensor(), ce_only);
  torch::Tensor total = torch::zeros({}, labels.options());
  for (size_t s = 0; s < terms.ce.size() && s < options.stage_weights.size(); ++s) {
    total = total + options.stage_weights[s] * terms.ce[s];
  }
  return total;
}

torch::Tensor AdaptationLoss(const WtMvsNetOutput& out, const AdaptSample& sample, const AdaptOptions& options) {
  torch::Tensor total = torch::zeros({}, sample.images.options());
  if (options.photometric_weight > 0) {
    total = total + options.photometric_weight * SelfSupervisedLoss(out, sample.images, sample.K, sample.E, options);
  }
  if (options.pseudo_label_weight > 0 && sample.labels.defined()) {
    total = total + options.pseudo_label_weight * PseudoLabelLoss(out, sample.labels, options);
  }
  return total;
}

AdaptSummary AdaptNetwork(const AdaptOptions& options, size_t count, const AdaptSampleLoader& load,
                          const torch::Device& device, WtMvsNet& net) {
  options.Check();
  AdaptSummary summary;
  if (!options.enabled() || count == 0) return summary;
  const auto start = std::chrono::steady_clock::now();
  std::mt19937 rng(static_cast<uint32_t>(options.seed));
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(options.learning_rate));
  net->eval();  // batch-norm statistics as loaded; the gradients still flow
  for (int step = 0; step < options.num_steps; ++step) {
    AdaptSample sample = load(static_cast<size_t>(rng() % count));
    const int64_t views = std::min<int64_t>(options.num_views, sample.images.size(1));
    sample.images = sample.images.slice(1, 0, views);
    sample.K = sample.K.slice(1, 0, views);
    sample.E = sample.E.slice(1, 0, views);
    AdaptSample crop = RandomCrop(sample, options.crop_height, options.crop_width, &rng);
    crop.images = crop.images.to(device);
    crop.K = crop.K.to(device);
    crop.E = crop.E.to(device);
    if (crop.labels.defined()) crop.labels = crop.labels.to(device);
    adam.zero_grad();
    const WtMvsNetOutput out = net->forward(crop.images, crop.K, crop.E, torch::tensor({crop.depth_min}).to(device),
                                            torch::tensor({crop.depth_max}).to(device));
    const torch::Tensor loss = AdaptationLoss(out, crop, options);
    if (loss.requires_grad()) {  // not when only labels count and this sample has none
      loss.backward();
      adam.step();
    }
    const double value = loss.item<double>();
    if (step == 0) summary.first_loss = value;
    summary.last_loss = value;
    ++summary.steps;
    if ((step + 1) % 25 == 0 || step + 1 == options.num_steps) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      LOG(INFO) << "Adapting to the scene: step " << step + 1 << "/" << options.num_steps << " loss " << value
                << ", " << elapsed / (step + 1) << " s/step";
    }
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace wtmvs::model
