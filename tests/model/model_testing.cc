#include "tests/model/model_testing.h"


#include <algorithm>

#include "model/image_tensor.h"
#include "model/losses.h"
#include "model/synth/renderer.h"
#include "model/synth/synth_workspace.h"

namespace wtmvs::testing {

model::WtMvsNetOutput TinyNetworkOutput() {
  torch::manual_seed(5);
  model::WtMvsNet net(model::WtMvsNetOptions::Tiny());
  net->eval();
  torch::NoGradGuard no_grad;
  const SyntheticBatch batch = MakeSyntheticBatch(3, 64, 80);
  return net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
}

std::vector<torch::Tensor> TinyNetworkGradients() {
  const SyntheticBatch b = MakeSyntheticBatch(3, 32, 48, 3);
  torch::manual_seed(5);
  model::WtMvsNet net(model::WtMvsNetOptions::Tiny());
  const model::WtMvsNetOutput out = net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max);
  model::LossOptions loss_options;
  loss_options.geo_weight = 0.5;
  model::WtMvsNetLoss(out, b.depth, b.K, b.E, loss_options).total.backward();
  std::vector<torch::Tensor> grads;
  for (const torch::Tensor& p : net->parameters()) grads.push_back(p.grad().defined() ? p.grad().clone() : p.grad());
  return grads;
}

bool GradientsAgree(const std::vector<torch::Tensor>& got, const std::vector<torch::Tensor>& expected,
                    double relative, std::string* why) {
  if (got.size() != expected.size()) {
    *why = "different numbers of parameters";
    return false;
  }
  double largest = 0;
  for (const torch::Tensor& g : expected) largest = std::max(largest, g.defined() ? g.abs().max().item<double>() : 0.0);
  size_t nonzero = 0;
  for (size_t k = 0; k < got.size(); ++k) {
    if (got[k].defined() != expected[k].defined()) {
      *why = "parameter " + std::to_string(k) + ": a gradient on one side only";
      return false;
    }
    if (!expected[k].defined()) continue;
    const double scale = expected[k].abs().max().item<double>();
    const double diff = (got[k] - expected[k]).abs().max().item<double>();
    if (!(diff <= relative * scale + 1e-6 * largest)) {
      *why = "parameter " + std::to_string(k) + ": differs by " + std::to_string(diff) + " at scale " +
             std::to_string(scale);
      return false;
    }
    nonzero += scale > 1e-6 * largest;
  }
  if (2 * nonzero <= got.size()) {
    *why = "only " + std::to_string(nonzero) + " of " + std::to_string(got.size()) + " gradients are nonzero";
    return false;
  }
  return true;
}

std::vector<torch::Tensor> OutputAndGradients(torch::nn::Module& module, torch::ScalarType dtype,
                                              const torch::Tensor& x0, const torch::Tensor& grad,
                                              const std::function<torch::Tensor(const torch::Tensor&)>& forward) {
  module.to(dtype);
  module.zero_grad();
  const torch::Tensor x = x0.to(dtype).detach().requires_grad_(true);
  const torch::Tensor out = forward(x);
  (out * grad.to(dtype)).sum().backward();
  std::vector<torch::Tensor> all = {out.detach(), x.grad()};
  for (const torch::Tensor& p : module.parameters()) all.push_back(p.grad());
  for (torch::Tensor& t : all) t = t.to(torch::kFloat64);
  return all;
}

SyntheticBatch MakeSyntheticBatch(int num_views, int height, int width, uint32_t seed) {
  synth::SynthOptions options;
  options.seed = seed;
  options.num_images = std::max(2, num_views);
  options.width = width;
  options.height = height;
  options.arc_deg = 8.0 * options.num_images;
  const synth::Scene scene = synth::MakeObjectScene(seed);
  const auto cameras = synth::MakeArcCameras(options);
  std::vector<torch::Tensor> images, Ks, Es, depths;
  for (int v = 0; v < num_views; ++v) {
    // Reference in the middle of the arc, sources on both sides.
    const int index = (num_views / 2 + (v % 2 ? -(v + 1) / 2 : v / 2)) % options.num_images;
    const synth::RenderedView view = synth::Render(scene, cameras[index], synth::RenderOptions());
    images.push_back(model::ImageToTensor(view.image));
    Ks.push_back(model::IntrinsicsTensor(cameras[index]));
    Es.push_back(model::ExtrinsicsTensor(cameras[index]));
    depths.push_back(model::MapToTensor(view.depth));
  }
  SyntheticBatch batch;
  batch.images = torch::stack(images).unsqueeze(0);
  batch.K = torch::stack(Ks).unsqueeze(0);
  batch.E = torch::stack(Es).unsqueeze(0);
  batch.depth = torch::stack(depths).unsqueeze(0);
  const torch::Tensor valid = batch.depth.select(1, 0);
  const torch::Tensor d = valid.masked_select(valid > 0);
  batch.depth_min = (d.min() * 0.9).view({1});
  batch.depth_max = (d.max() * 1.1).view({1});
  return batch;
}

void WriteBlendedMvsScene(const std::string& root, const std::string& scene, int num_views, int height, int width,
                          uint32_t seed) {
  synth::SynthOptions options;
  options.seed = seed;
  options.num_images = num_views;
  options.width = width;
  options.height = height;
  options.arc_deg = 8.0 * num_views;
  options.num_points = 800;
  synth::WriteBlendedMvsScene(root, scene, synth::SynthesizeScene(options));
}

}  // namespace wtmvs::testing
