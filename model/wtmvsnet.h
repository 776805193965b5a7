// WT-MVSNet (paper Sec. 3): FPN -> [pass A: stage-1 depth without WET ->
// WET on the 1/4 features -> pathway into 1/2 and 1] -> a 3-stage cascade of
// cost volume + regularizer (CT or 3D CNN) + softmax + winner-take-all.
//
// Shape legend: B batch, V views (0 = reference), D hypotheses, H x W image.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/cost_transformer.h"
#include "model/cost_volume.h"
#include "model/epipolar_attention.h"
#include "model/fpn.h"
#include "model/regnet3d.h"
#include "model/wtmvsnet_options.h"

namespace wtmvs::model {

// Stage-1 hypotheses spanning [depth_min, depth_max] (both [B]), uniform in
// depth or in inverse depth: [B, D, H, W].
torch::Tensor InitialHypotheses(const torch::Tensor& depth_min, const torch::Tensor& depth_max, int64_t num,
                                int64_t height, int64_t width, DepthSampling sampling);

// Later stages: `num` hypotheses `interval` ([B]) apart, centred on the
// previous depth [B, H, W] and shifted to stay inside [depth_min, depth_max].
torch::Tensor RefinedHypotheses(const torch::Tensor& depth, const torch::Tensor& depth_min,
                                const torch::Tensor& depth_max, int64_t num, const torch::Tensor& interval);

struct DepthReadout {
  torch::Tensor depth;            // [B, H, W] winner-take-all
  torch::Tensor expected_depth;   // [B, H, W] sum of p * d (differentiable)
  torch::Tensor confidence;       // [B, H, W] max probability
  torch::Tensor confidence_sum4;  // [B, H, W] probability mass of the 4 hypotheses around the winner
};
// prob, hypotheses: [B, D, H, W].
DepthReadout ReadDepth(const torch::Tensor& prob, const torch::Tensor& hypotheses);

struct StageOutput {
  DepthReadout readout;
  torch::Tensor hypotheses;  // [B, D, h, w]
  torch::Tensor prob;        // [B, D, h, w] probability volume
};

struct WtMvsNetOutput {
  std::vector<StageOutput> stages;  // coarse to fine, at 1/4, 1/2, 1 of the padded size
  torch::Tensor depth;              // [B, H, W] final depth, input size
  torch::Tensor confidence;         // [B, H, W] final max probability, input size
  torch::Tensor pass_a_depth;       // [B, H/4, W/4] depth that placed the epipolar windows (WET only)
};

// The confidence map written with the depth ([B, H, W] at the output size):
//   "final"  the final stage's max probability (WtMvsNetOutput::confidence);
//   "sum4"   the final stage's probability mass around the winner;
//   "stages" the product over stages of that mass, each upsampled (nearest):
//            low wherever any stage, the full-range one included, was unsure.
// Throws std::invalid_argument unless `rule` is one of the three.
void CheckConfidenceRule(const std::string& rule);
torch::Tensor ConfidenceMap(const WtMvsNetOutput& out, const std::string& rule);

// The depth written ([B, H, W] at the output size) from the final stage:
//   "wta"   winner-take-all (the paper; WtMvsNetOutput::depth);
//   "local" the probability-weighted mean of the winner and its two
//           neighbouring hypotheses (renormalised over the three): sub-
//           hypothesis depth where the distribution is peaked, the winner
//           where a neighbour is outside the volume;
//   "expectation" the mean over every final-stage hypothesis.
// Throws std::invalid_argument unless `rule` is one of the three.
void CheckDepthReadout(const std::string& rule);
torch::Tensor DepthMap(const WtMvsNetOutput& out, const std::string& rule);

// The FPN features of one view, padded as forward pads its images:
// {[1, 4b, Hp/4, Wp/4], [1, 2b, Hp/2, Wp/2], [1, b, Hp, Wp]}.
using ViewFeatures = std::vector<torch::Tensor>;

class WtMvsNetImpl : public torch::nn::Module {
 public:
  explicit WtMvsNetImpl(const WtMvsNetOptions& options);
  void reset();

  // images [B, V, 3, H, W] in [0, 1]; K [B, V, 3, 3] for the H x W images;
  // E [B, V, 4, 4] world to camera; depth_min, depth_max [B].
  // Any H x W: inputs are padded to multiples of 4 and outputs cropped.
  WtMvsNetOutput forward(const torch::Tensor& images, const torch::Tensor& K, const torch::Tensor& E,
                         const torch::Tensor& depth_min, const torch::Tensor& depth_max);
  // Inference (no autograd, B = 1) with the views' FPN features given where
  // known: `features` holds V entries, an empty one is computed and filled
  // in. The same output as forward (the FPN takes images one at a time
  // there too), without the FPN of the views given.
  WtMvsNetOutput forward(const torch::Tensor& images, const torch::Tensor& K, const torch::Tensor& E,
                         const torch::Tensor& depth_min, const torch::Tensor& depth_max,
                         std::vector<ViewFeatures>* features);

  WtMvsNetOptions options;

 private:
  StageOutput RunStage(int stage, const std::vector<torch::Tensor>& features, const torch::Tensor& projs,
                       const torch::Tensor& hypotheses, std::vector<torch::Tensor>* view_weights,
                       const std::vector<torch::Tensor>& greys);
  torch::Tensor Regularize(int stage, const torch::Tensor& volume);

  FeatureNet feature{nullptr};
  Wet wet{nullptr};
  torch::nn::Conv2d reduce1{nullptr}, reduce2{nullptr}, smooth1{nullptr}, smooth2{nullptr};
  CostVolume cost_volume{nullptr};
  torch::nn::ModuleList regularizers{nullptr};
};
TORCH_MODULE(WtMvsNet);

}  // namespace wtmvs::model
