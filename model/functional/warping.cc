#include "model/functional/warping.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

torch::Tensor ProjectionMatrix(const torch::Tensor& K, const torch::Tensor& E) {
  torch::Tensor K4 = torch::eye(4, K.options()).unsqueeze(0).repeat({K.size(0), 1, 1});
  K4.index_put_({torch::indexing::Slice(), torch::indexing::Slice(0, 3), torch::indexing::Slice(0, 3)}, K);
  return torch::matmul(K4, E);
}

torch::Tensor ScaleIntrinsics(const torch::Tensor& K, double scale) {
  torch::Tensor S = torch::tensor({scale, scale, 1.0}, K.options()).view({3, 1});
  return K * S;  // rows 0 and 1 scaled: fx, s, cx and fy, cy
}

torch::Tensor RelativeProjection(const torch::Tensor& src_proj, const torch::Tensor& ref_proj) {
  return torch::matmul(src_proj, torch::inverse(ref_proj));
}

torch::Tensor ProjectPixels(const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                            const torch::Tensor& xy, const torch::Tensor& depth, torch::Tensor* z) {
  const torch::Tensor proj = RelativeProjection(src_proj, ref_proj);
  const torch::Tensor rot = proj.slice(1, 0, 3).slice(2, 0, 3);    // [B, 3, 3]
  const torch::Tensor trans = proj.slice(1, 0, 3).slice(2, 3, 4);  // [B, 3, 1]
  const torch::Tensor ones = torch::ones_like(xy.select(-1, 0));
  const torch::Tensor pix = torch::stack({xy.select(-1, 0), xy.select(-1, 1), ones}, 1);  // [B, 3, P]
  const torch::Tensor pts = torch::matmul(rot, pix) * depth.unsqueeze(1) + trans;        // [B, 3, P]
  const torch::Tensor zz = pts.select(1, 2);
  const torch::Tensor safe_z = torch::where(zz.abs() < 1e-6, torch::full_like(zz, 1e-6), zz);
  if (z) *z = zz;
  return torch::stack({pts.select(1, 0) / safe_z, pts.select(1, 1) / safe_z}, -1);  // [B, P, 2]
}

torch::Tensor PixelGrid(int64_t height, int64_t width, const torch::TensorOptions& options) {
  const torch::Tensor ys = torch::arange(height, options).view({height, 1}).expand({height, width});
  const torch::Tensor xs = torch::arange(width, options).view({1, width}).expand({height, width});
  return torch::stack({xs, ys}, -1).reshape({1, height * width, 2});
}

torch::Tensor ProjectToSource(const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                              const torch::Tensor& depth, torch::Tensor* z) {
  const int64_t B = depth.size(0), D = depth.size(1), H = depth.size(2), W = depth.size(3);
  // Every hypothesis plane shares the pixel grid: [B, D * H * W, 2].
  const torch::Tensor xy = PixelGrid(H, W, depth.options()).expand({B * D, H * W, 2}).reshape({B, D * H * W, 2});
  torch::Tensor zz;
  const torch::Tensor out = ProjectPixels(src_proj, ref_proj, xy, depth.reshape({B, D * H * W}), &zz);
  if (z) *z = zz.view({B, D, H, W});
  return out.view({B, D, H, W, 2});
}

torch::Tensor PixelsToGrid(const torch::Tensor& xy, int64_t height, int64_t width) {
  const torch::Tensor x = xy.select(-1, 0) / ((width - 1) / 2.0) - 1;
  const torch::Tensor y = xy.select(-1, 1) / ((height - 1) / 2.0) - 1;
  return torch::stack({x, y}, -1);
}

torch::Tensor HomographyWarp(const torch::Tensor& src, const torch::Tensor& src_proj,
                             const torch::Tensor& ref_proj, const torch::Tensor& depth,
                             torch::Tensor* valid) {
  const int64_t B = src.size(0), C = src.size(1), Hs = src.size(2), Ws = src.size(3);
  const int64_t D = depth.size(1), H = depth.size(2), W = depth.size(3);
  torch::Tensor z;
  const torch::Tensor xy = ProjectToSource(src_proj, ref_proj, depth, &z);  // [B, D, H, W, 2]
  const torch::Tensor grid = PixelsToGrid(xy, Hs, Ws).view({B, D * H, W, 2});
  // [B, C, D*H, W] -> [B, C, D, H, W]
  const torch::Tensor warped =
      F::grid_sample(src, grid,
                     F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(true))
          .view({B, C, D, H, W});
  if (valid) *valid = ValidProjection(xy, z, Hs, Ws, src.scalar_type());
  return warped;
}

torch::Tensor ValidProjection(const torch::Tensor& xy, const torch::Tensor& z, int64_t height, int64_t width,
                              torch::ScalarType dtype) {
  const torch::Tensor x = xy.select(-1, 0), y = xy.select(-1, 1);
  return ((z > 1e-6) & (x >= -0.5) & (x <= width - 0.5) & (y >= -0.5) & (y <= height - 0.5)).to(dtype);
}

}  // namespace wtmvs::model
