#include "tests/model/model_testing.h"

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "model/image_tensor.h"
#include "model/synth/renderer.h"
#include "model/synth/synth_workspace.h"
#include "model/train/mvsnet_io.h"

namespace wtmvs::testing {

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
    depths.push_back(torch::from_blob(const_cast<float*>(view.depth.data.data()), {height, width}).clone());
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
  options.num_images = num_views;
  options.width = width;
  options.height = height;
  options.arc_deg = 8.0 * num_views;
  const synth::Scene world = synth::MakeObjectScene(seed);
  const auto cameras = synth::MakeArcCameras(options);
  const std::string dir = root + "/" + scene;
  char id[16];
  for (int v = 0; v < num_views; ++v) {
    std::snprintf(id, sizeof(id), "%08d", v);
    const synth::RenderedView view = synth::Render(world, cameras[v], synth::RenderOptions());
    bridge::WriteRgbImage(dir + "/blended_images/" + id + ".png", view.image);
    train::WritePfm(dir + "/rendered_depth_maps/" + id + ".pfm", view.depth);
    train::MvsnetCamera cam;
    cam.intrinsic = cameras[v].K;
    cam.extrinsic.topLeftCorner<3, 3>() = cameras[v].R;
    cam.extrinsic.topRightCorner<3, 1>() = cameras[v].t;
    float lo = 1e9f, hi = 0;
    for (float d : view.depth.data) {
      if (d > 0) {
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    }
    cam.depth_min = 0.9 * lo;
    cam.depth_max = 1.1 * hi;
    train::WriteMvsnetCamera(dir + "/cams/" + std::string(id) + "_cam.txt", cam);
  }
  std::ofstream pair(dir + "/cams/pair.txt");
  pair << num_views << "\n";
  for (int v = 0; v < num_views; ++v) {
    std::vector<int> srcs;
    for (int k = 0; k < num_views; ++k) {
      if (k != v) srcs.push_back(k);
    }
    // Nearest views on the arc first.
    std::stable_sort(srcs.begin(), srcs.end(), [v](int a, int b) { return std::abs(a - v) < std::abs(b - v); });
    pair << v << "\n" << srcs.size();
    for (size_t k = 0; k < srcs.size(); ++k) pair << " " << srcs[k] << " " << 100 - static_cast<int>(k);
    pair << "\n";
  }
}

}  // namespace wtmvs::testing
