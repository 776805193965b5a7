// Options of per-scene self-supervised adaptation (`dense --WTMVS.adapt_*`),
// without LibTorch.
#pragma once

#include <cstdint>
#include <vector>

namespace wtmvs::model {

struct AdaptOptions {
  // Adam steps on the workspace's own images before the photometric pass
  // (0: off, the network as loaded).
  int num_steps = 0;
  double learning_rate = 5e-5;
  // Random crop of the network-size images (same window in every view;
  // larger than the images: the whole image).
  int crop_height = 256;
  int crop_width = 320;
  // Views per step: the reference and the first num_views - 1 of its sources.
  int num_views = 3;
  // Loss = sum over stages of stage_weights[s] * (photometric + smoothness_weight * smoothness).
  std::vector<double> stage_weights = {0.5, 1.0, 2.0};
  double smoothness_weight = 1e-3;
  // Weight of the photometric loss (and its smoothness term); 0 with
  // pseudo_label_rounds > 0 learns from the pseudo-labels alone.
  double photometric_weight = 1.0;
  // Self-training on pseudo-labels (0: off, the photometric loss alone).
  // Each round computes every reference's depth with the current weights,
  // keeps what passes the geometric filter (WTMVS.filter_*) as labels, then
  // runs num_steps steps of photometric_weight * photometric +
  // pseudo_label_weight * the training cross-entropy on the labels.
  int pseudo_label_rounds = 0;
  double pseudo_label_weight = 1.0;
  uint64_t seed = 0;

  bool enabled() const { return num_steps > 0; }
  void Check() const;  // throws std::invalid_argument
};

}  // namespace wtmvs::model
