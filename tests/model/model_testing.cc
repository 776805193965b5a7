#include "tests/model/model_testing.h"


#include "model/image_tensor.h"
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
