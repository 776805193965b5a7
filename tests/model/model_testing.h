// A small rendered multi-view batch with exact ground truth, for model tests.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/wtmvsnet.h"

namespace wtmvs::testing {

struct SyntheticBatch {
  torch::Tensor images;     // [1, V, 3, H, W]
  torch::Tensor K;          // [1, V, 3, 3]
  torch::Tensor E;          // [1, V, 4, 4]
  torch::Tensor depth;      // [1, V, H, W] ground truth (0 = empty)
  torch::Tensor depth_min;  // [1]
  torch::Tensor depth_max;  // [1]
};

// Views of the synthesizer's object scene on a short arc.
SyntheticBatch MakeSyntheticBatch(int num_views, int height, int width, uint32_t seed = 0);

// The tiny preset's network (seed 5, eval mode, no autograd) on
// MakeSyntheticBatch(3, 64, 80), with the process-wide kernel switches as
// they are at the call: two calls compare two settings of a switch.
model::WtMvsNetOutput TinyNetworkOutput();

// Every parameter's gradient (clones; undefined where a parameter takes
// none) of the training loss (WtMvsNetLoss, geometric weight 0.5) of the
// tiny preset's network (seed 5, training mode) on MakeSyntheticBatch(3, 32,
// 48, 3), with the process-wide kernel switches as they are at the call.
std::vector<torch::Tensor> TinyNetworkGradients();

// Whether two sets of gradients agree: each within `relative` of its own
// largest magnitude, plus 1e-6 of the largest over all (gradients that are
// zero but for rounding, as a bias before a batch norm); more than half of
// them nonzero. *why says what does not.
bool GradientsAgree(const std::vector<torch::Tensor>& got, const std::vector<torch::Tensor>& expected,
                    double relative, std::string* why);

// For checks of a kernel against the module it replaces: with `module` and
// x0 cast to `dtype` (the module's gradients zeroed), out = forward(x), then
// the gradients of sum(out * grad); returns out, x's gradient and those of
// the module's parameters (in its order), each in double.
std::vector<torch::Tensor> OutputAndGradients(torch::nn::Module& module, torch::ScalarType dtype,
                                              const torch::Tensor& x0, const torch::Tensor& grad,
                                              const std::function<torch::Tensor(const torch::Tensor&)>& forward);

// Writes `num_views` rendered views of one scene in the BlendedMVS layout
// under ROOT/SCENE (PNG images, cams with depth ranges, PFM depth, pair.txt).
void WriteBlendedMvsScene(const std::string& root, const std::string& scene, int num_views, int height, int width,
                          uint32_t seed = 0);

}  // namespace wtmvs::testing
