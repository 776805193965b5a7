// Conversions between colmap_bridge's plain images/cameras and tensors.
#pragma once

#include <torch/types.h>

#include "colmap_bridge/image_io.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"

namespace wtmvs::model {

// [3, H, W] float32 RGB in [0, 1] (a copy).
torch::Tensor ImageToTensor(const bridge::RgbImage& image);

// Inverse of ImageToTensor; accepts [3, H, W] on any device.
bridge::RgbImage TensorToImage(const torch::Tensor& tensor);

// A 1-channel map (depth, confidence) as [H, W] float32 (a copy), and back
// (non-finite values become 0, so the result can always be written).
torch::Tensor MapToTensor(const bridge::Mat& map);
bridge::Mat TensorToMap(const torch::Tensor& tensor);

// [3, 3] intrinsics and [4, 4] world-to-camera extrinsics, float32.
torch::Tensor IntrinsicsTensor(const bridge::MvsCamera& camera);
torch::Tensor ExtrinsicsTensor(const bridge::MvsCamera& camera);

}  // namespace wtmvs::model
