#include "colmap_bridge/camera_models.h"

namespace wtmvs::bridge {

const std::vector<CameraModelInfo>& CameraModels() {
  using K = ProjectionKind;
  static const std::vector<CameraModelInfo> models = {
      {0, "SIMPLE_PINHOLE", 3, K::kPerspective, "f, cx, cy", 0, 0, 1, 2},
      {1, "PINHOLE", 4, K::kPerspective, "fx, fy, cx, cy", 0, 1, 2, 3},
      {2, "SIMPLE_RADIAL", 4, K::kPerspective, "f, cx, cy, k", 0, 0, 1, 2},
      {3, "RADIAL", 5, K::kPerspective, "f, cx, cy, k1, k2", 0, 0, 1, 2},
      {4, "OPENCV", 8, K::kPerspective, "fx, fy, cx, cy, k1, k2, p1, p2", 0, 1, 2, 3},
      {5, "OPENCV_FISHEYE", 8, K::kFisheye, "fx, fy, cx, cy, k1, k2, k3, k4", 0, 1, 2, 3},
      {6, "FULL_OPENCV", 12, K::kPerspective,
       "fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6", 0, 1, 2, 3},
      {7, "FOV", 5, K::kPerspective, "fx, fy, cx, cy, omega", 0, 1, 2, 3},
      {8, "SIMPLE_RADIAL_FISHEYE", 4, K::kFisheye, "f, cx, cy, k", 0, 0, 1, 2},
      {9, "RADIAL_FISHEYE", 5, K::kFisheye, "f, cx, cy, k1, k2", 0, 0, 1, 2},
      {10, "THIN_PRISM_FISHEYE", 12, K::kFisheye,
       "fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, sx1, sy1", 0, 1, 2, 3},
      {11, "RAD_TAN_THIN_PRISM_FISHEYE", 16, K::kFisheye,
       "fx, fy, cx, cy, k0, k1, k2, k3, k4, k5, p0, p1, s0, s1, s2, s3", 0, 1, 2, 3},
      {12, "SIMPLE_DIVISION", 4, K::kPerspective, "f, cx, cy, k", 0, 0, 1, 2},
      {13, "DIVISION", 5, K::kPerspective, "fx, fy, cx, cy, k", 0, 1, 2, 3},
      {14, "SIMPLE_FISHEYE", 3, K::kFisheye, "f, cx, cy", 0, 0, 1, 2},
      {15, "FISHEYE", 4, K::kFisheye, "fx, fy, cx, cy", 0, 1, 2, 3},
      // EUCM with alpha = 0 is a pinhole (beta then has no effect).
      {16, "EUCM", 6, K::kPerspective, "fx, fy, cx, cy, alpha, beta", 0, 1, 2, 3},
      // No focal length or principal point; the indices are unused.
      {17, "EQUIRECTANGULAR", 2, K::kSpherical, "w, h", -1, -1, -1, -1},
  };
  return models;
}

const CameraModelInfo* FindCameraModel(int id) {
  for (const auto& model : CameraModels()) {
    if (model.id == id) return &model;
  }
  return nullptr;
}

const CameraModelInfo* FindCameraModel(const std::string& name) {
  for (const auto& model : CameraModels()) {
    if (name == model.name) return &model;
  }
  return nullptr;
}

std::vector<int> ExtraParamIndices(const CameraModelInfo& model) {
  std::vector<int> extra;
  for (int i = 0; i < model.num_params; ++i) {
    if (model.kind == ProjectionKind::kSpherical ||
        (i != model.fx_idx && i != model.fy_idx && i != model.cx_idx && i != model.cy_idx)) {
      extra.push_back(i);
    }
  }
  return extra;
}

}  // namespace wtmvs::bridge
