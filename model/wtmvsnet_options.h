// Every hyperparameter of WT-MVSNet in one place, without LibTorch, so that
// the CLI can parse and check options without the network. Serialised into
// checkpoints. Presets: Paper() (the numbers of the paper and our documented
// choices where it is silent, docs/model.md) and Tiny() (for tests).
#pragma once

#include <array>
#include <string>
#include <vector>

namespace wtmvs::model {

enum class Regularizer { kCostTransformer, kCnn3d };
enum class DepthSampling { kLinear, kInverse };

// "ct" | "cnn3d", "linear" | "inverse"; throw std::invalid_argument.
Regularizer ParseRegularizer(const std::string& name);
DepthSampling ParseDepthSampling(const std::string& name);
const char* RegularizerName(Regularizer r);
const char* DepthSamplingName(DepthSampling s);

struct WtMvsNetOptions {
  // FPN: base channels b; features 4b / 2b / b at 1/4, 1/2, 1 resolution.
  int fpn_base_channels = 8;
  // Cascade: hypotheses per stage and interval ratios to the base interval
  // (depth range / num_base_planes).
  std::vector<int> num_depths = {48, 32, 8};
  std::vector<double> interval_ratios = {4.0, 1.0, 0.5};
  int num_base_planes = 192;
  DepthSampling stage1_sampling = DepthSampling::kLinear;

  // WET on the 1/4 features.
  bool use_wet = true;
  int wet_num_blocks = 1;
  int wet_window = 16;
  int wet_num_heads = 8;
  double wet_mlp_ratio = 4.0;
  // Add the upsampled transformed features into the 1/2 and 1 features.
  bool wet_pathway = true;

  // Cost volume: group-wise correlation with per-view pixel-wise weights.
  int num_groups = 8;
  bool use_view_weights = true;
  // Not in the paper: one more cost-volume channel, the zero-mean NCC of the
  // grey images over ncc_window x ncc_window patches at each stage's
  // resolution (0: off; odd >= 3). docs/model.md "NCC channel".
  int ncc_window = 0;

  // Regularizer.
  Regularizer regularizer = Regularizer::kCostTransformer;
  // CT: embedding dim C', 3D window (d, h, w), blocks (each W-MSA + SW-MSA +
  // patch merging), heads at the first level (doubled per level).
  int ct_embed_dim = 32;
  std::array<int, 3> ct_window = {2, 8, 10};
  int ct_num_blocks = 3;
  int ct_num_heads = 2;
  double ct_mlp_ratio = 4.0;
  // 3D CNN (CasMVSNet CostRegNet) base channels.
  int cnn3d_base_channels = 8;

  // Inference: windows per attention chunk (0 = all at once). Chunking only
  // applies when autograd is off.
  int attention_chunk = 4;

  int NumStages() const { return static_cast<int>(num_depths.size()); }
  // Feature channels of stage s (0 = coarsest).
  int StageChannels(int s) const { return fpn_base_channels << (2 - s); }

  // Throws std::invalid_argument naming the offending option.
  void Check() const;

  static WtMvsNetOptions Paper();
  static WtMvsNetOptions Tiny();
  // "paper" | "tiny"; throws std::invalid_argument.
  static WtMvsNetOptions Preset(const std::string& name);

  // "key=value" lines, and back (unknown keys are errors).
  std::string Serialize() const;
  static WtMvsNetOptions Deserialize(const std::string& text);
};

// Which pixels the geometric consistency loss sums over: the paper's union of
// valid pixels and pixels within the thresholds, or their intersection.
enum class GeoPixelSet { kUnion, kIntersection };

struct LossOptions {
  double ce_weight = 2.0;   // lambda_1
  double geo_weight = 1.0;  // lambda_2 (0 disables Geo loss)
  double geo_gamma = 100.0;
  std::vector<double> geo_tau_pixels = {3, 2, 1};        // tau_1 per stage
  std::vector<double> geo_tau_depth = {0.1, 0.05, 0.01};  // tau_2 per stage
  GeoPixelSet geo_pixel_set = GeoPixelSet::kUnion;

  void Check(int num_stages) const;
};

}  // namespace wtmvs::model
