// Training datasets in the MVSNet layouts, behind one interface.
//
// DTU training (MVSNet preprocessing):
//   ROOT/Cameras/train/{id:08d}_cam.txt   K for the 1/4 of 640x512 (scaled x4 here)
//   ROOT/Cameras/pair.txt                 shared by every scan
//   ROOT/Rectified/scanN_train/rect_{id+1:03d}_{light}_r5000.png   640x512, light 0-6
//   ROOT/Depths_raw/scanN/depth_map_{id:04d}.pfm   1200x1600: halved, centre-cropped to 512x640
//     or ROOT/Depths/scanN_train/depth_map_{id:04d}.pfm   128x160, upsampled x4
// BlendedMVS:
//   ROOT/SCENE/blended_images/{id:08d}.jpg, ROOT/SCENE/cams/{id:08d}_cam.txt,
//   ROOT/SCENE/cams/pair.txt, ROOT/SCENE/rendered_depth_maps/{id:08d}.pfm
// Scenes are the sub-folders (BlendedMVS) or scanN_train folders (DTU), or
// those listed one per line in ROOT/list.txt when present.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/train/train_options.h"

namespace wtmvs::train {

struct MvsSample {
  torch::Tensor images;  // [V, 3, H, W] RGB in [0, 1], view 0 = reference
  torch::Tensor K;       // [V, 3, 3]
  torch::Tensor E;       // [V, 4, 4] world to camera
  torch::Tensor depth;   // [V, H, W] ground truth, 0 = unknown
  float depth_min = 0;   // of the reference view
  float depth_max = 0;
  std::string id;        // "scene/ref"
};

class MvsDataset {
 public:
  virtual ~MvsDataset() = default;
  virtual size_t size() const = 0;
  // Loads sample `index`; `rng` drives crops and lighting.
  virtual MvsSample Get(size_t index, std::mt19937* rng) const = 0;
};

// type "dtu" | "blendedmvs". Throws bridge::InputError for a bad layout.
std::unique_ptr<MvsDataset> OpenDataset(const std::string& type, const std::string& root,
                                        const DatasetOptions& options);

}  // namespace wtmvs::train
