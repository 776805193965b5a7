// COLMAP's camera models (ids 0-10 of COLMAP 3.8, 11-17 of current COLMAP):
// names, parameter counts and which parameters are focal lengths, principal
// point and distortion.
#pragma once

#include <string>
#include <vector>

namespace wtmvs::bridge {

enum class ProjectionKind {
  kPerspective,  // a pinhole when every distortion parameter is zero
  kFisheye,      // never a pinhole, even with zero distortion
  kSpherical,
};

struct CameraModelInfo {
  int id;
  const char* name;
  int num_params;
  ProjectionKind kind;
  // Parameter order as COLMAP prints it, e.g. "fx, fy, cx, cy, k1, k2, p1, p2".
  const char* params_info;
  // Indices into the parameter vector; fx == fy for single-focal models.
  int fx_idx, fy_idx, cx_idx, cy_idx;
};

// All known models, ordered by id.
const std::vector<CameraModelInfo>& CameraModels();

// nullptr if unknown.
const CameraModelInfo* FindCameraModel(int id);
const CameraModelInfo* FindCameraModel(const std::string& name);

// Indices of the parameters that are neither focal length nor principal point.
std::vector<int> ExtraParamIndices(const CameraModelInfo& model);

}  // namespace wtmvs::bridge
