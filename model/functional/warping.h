// Differentiable plane-sweep warping (free functions, no parameters).
//
// Cameras are 4x4 projection matrices P = [K 0; 0 1] * E (E world-to-camera),
// pixels in the MVS convention (integer indices are pixel centres), so that a
// pixel grid maps to grid_sample coordinates with align_corners = true.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// [B, 4, 4] from intrinsics [B, 3, 3] and extrinsics [B, 4, 4].
torch::Tensor ProjectionMatrix(const torch::Tensor& K, const torch::Tensor& E);

// Intrinsics of a feature map `scale` times the image size: fx, fy, cx, cy
// multiplied by scale (pixel i of the feature map is image pixel i / scale).
torch::Tensor ScaleIntrinsics(const torch::Tensor& K, double scale);

// Warps source features into the reference view for every depth hypothesis.
//   src:   [B, C, H, W]      source features
//   src_proj, ref_proj: [B, 4, 4]
//   depth: [B, D, H, W]      reference depth hypotheses (camera z)
// Returns [B, C, D, H, W]; *valid (if given) receives [B, D, H, W] floats, 1
// where the point is in front of the source camera and inside its image.
torch::Tensor HomographyWarp(const torch::Tensor& src, const torch::Tensor& src_proj,
                             const torch::Tensor& ref_proj, const torch::Tensor& depth,
                             torch::Tensor* valid = nullptr);

// [B, 4, 4]: src_proj * ref_proj^-1, mapping reference (x d, y d, d, 1) to
// the source's homogeneous pixel (rows 0-2 are used).
torch::Tensor RelativeProjection(const torch::Tensor& src_proj, const torch::Tensor& ref_proj);

// Moves pixels with depths from the reference into the source view.
//   xy: [B, P, 2] reference pixels (x, y); depth: [B, P]
// Returns source pixels [B, P, 2]; *z receives the source depths [B, P].
torch::Tensor ProjectPixels(const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                            const torch::Tensor& xy, const torch::Tensor& depth,
                            torch::Tensor* z = nullptr);

// The pixel grid of an H x W map as [1, H * W, 2] (x, y), row-major.
torch::Tensor PixelGrid(int64_t height, int64_t width, const torch::TensorOptions& options);

// Projects reference pixels with the given depths into the source view.
//   depth: [B, D, H, W]; returns source pixel coordinates [B, D, H, W, 2]
//   (x, y) and *z the source camera depth [B, D, H, W].
torch::Tensor ProjectToSource(const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                              const torch::Tensor& depth, torch::Tensor* z = nullptr);

// 1 (as `dtype`) where a point projected by ProjectToSource (xy [..., 2],
// source depth z [...]) is in front of the camera and inside the source's
// width x height image (pixel centres +- 0.5), else 0.
torch::Tensor ValidProjection(const torch::Tensor& xy, const torch::Tensor& z, int64_t height, int64_t width,
                              torch::ScalarType dtype);

// Pixel coordinates [..., 2] to grid_sample's [-1, 1] (align_corners = true).
torch::Tensor PixelsToGrid(const torch::Tensor& xy, int64_t height, int64_t width);

}  // namespace wtmvs::model
