// Per-scene self-supervised adaptation: a few Adam steps of the network on
// the images it is about to reconstruct, with the photometric loss of
// model/adapt/photometric_loss.h at every cascade stage and, for
// self-training, the training cross-entropy on pseudo-labels (depth the
// geometric filter kept). No ground truth; the network's batch-norm
// statistics stay as loaded (eval mode, gradients on).
#pragma once

#include <cstdint>
#include <functional>

#include <torch/torch.h>

#include "model/adapt/adapt_options.h"
#include "model/wtmvsnet.h"

namespace wtmvs::model {

// One reference with its sources at the network size.
struct AdaptSample {
  torch::Tensor images;  // [1, V, 3, H, W] in [0, 1], view 0 the reference
  torch::Tensor K;       // [1, V, 3, 3]
  torch::Tensor E;       // [1, V, 4, 4]
  float depth_min = 0, depth_max = 0;
  torch::Tensor labels;  // [1, H, W] pseudo-label depth of the reference, 0: none; undefined: no labels
};
// Loads sample `index` of `count` (e.g. one reference image of a workspace).
using AdaptSampleLoader = std::function<AdaptSample(size_t index)>;

struct AdaptSummary {
  int64_t steps = 0;
  double first_loss = 0;  // total loss of the first and the last step
  double last_loss = 0;
  double seconds = 0;
};

// The photometric loss of one sample at every stage, weighted by
// options.stage_weights (not by photometric_weight).
torch::Tensor SelfSupervisedLoss(const WtMvsNetOutput& out, const torch::Tensor& images, const torch::Tensor& K,
                                 const torch::Tensor& E, const AdaptOptions& options);

// The training cross-entropy (model/losses.h) against labels [1, H, W]
// (0: unlabelled) at every stage, weighted by options.stage_weights.
torch::Tensor PseudoLabelLoss(const WtMvsNetOutput& out, const torch::Tensor& labels, const AdaptOptions& options);

// What AdaptNetwork minimises for one sample: photometric_weight *
// SelfSupervisedLoss + pseudo_label_weight * PseudoLabelLoss (when the sample
// has labels).
torch::Tensor AdaptationLoss(const WtMvsNetOutput& out, const AdaptSample& sample, const AdaptOptions& options);

// Runs options.num_steps steps over samples drawn at random from `count`
// (crop, first num_views views), updating `net` in place; it is left in eval mode.
AdaptSummary AdaptNetwork(const AdaptOptions& options, size_t count, const AdaptSampleLoader& load,
                          const torch::Device& device, WtMvsNet& net);

}  // namespace wtmvs::model
