#include "colmap_bridge/mvs_camera.h"

#include <cmath>

#include "colmap_bridge/errors.h"

namespace wtmvs::bridge {

Eigen::Vector3d MvsCamera::Project(const Eigen::Vector3d& X) const {
  const Eigen::Vector3d x = K * (R * X + t);
  return Eigen::Vector3d(x(0) / x(2), x(1) / x(2), x(2));
}

Eigen::Vector3d MvsCamera::Unproject(double col, double row, double depth) const {
  const Eigen::Vector3d x_cam = depth * (K.inverse() * Eigen::Vector3d(col, row, 1.0));
  return R.transpose() * (x_cam - t);
}

Eigen::Matrix<double, 3, 4> MvsCamera::ProjectionMatrix() const {
  Eigen::Matrix<double, 3, 4> Rt;
  Rt.leftCols<3>() = R;
  Rt.col(3) = t;
  return K * Rt;
}

MvsCamera MvsCamera::Rescaled(int new_width, int new_height) const {
  MvsCamera scaled = *this;
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  scaled.width = new_width;
  scaled.height = new_height;
  scaled.K(0, 0) *= sx;
  scaled.K(0, 2) *= sx;
  scaled.K(1, 1) *= sy;
  scaled.K(1, 2) *= sy;
  return scaled;
}

MvsCamera MvsCamera::QuarterTurned() const {
  // Turned pixel = A * pixel; camera axes X' = Y, Y' = -X (Q), so that
  // K' R' = A K R with R' = Q R and K' = A K Q^T.
  Eigen::Matrix3d A;
  A << 0, 1, 0, -1, 0, width - 1, 0, 0, 1;
  Eigen::Matrix3d Q;
  Q << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  MvsCamera turned = *this;
  turned.width = height;
  turned.height = width;
  turned.K = A * K * Q.transpose();
  turned.R = Q * R;
  turned.t = Q * t;
  return turned;
}

bool BaselinesMostlyVertical(const MvsCamera& reference, const std::vector<const MvsCamera*>& sources) {
  double horizontal = 0, vertical = 0, forward = 0;
  for (const MvsCamera* source : sources) {
    const Eigen::Vector3d baseline = reference.R * source->Center() + reference.t;  // in the reference frame
    horizontal += std::abs(baseline.x());
    vertical += std::abs(baseline.y());
    forward += std::abs(baseline.z());
  }
  // Clearly vertical, and not a forward motion (whose epipolar lines fan out
  // from the image centre in every direction).
  return vertical > 2 * horizontal && vertical > forward;
}

MvsCamera MakeMvsCamera(const Camera& camera, const Image& image, const std::string& source) {
  const CameraModelInfo& model = camera.Model();
  const std::string who = Str("image '", image.name, "' (camera ", camera.camera_id, ", ",
                              model.name, ")");
  const char* hint = "; run `colmap image_undistorter` and use its output as the workspace";
  if (model.kind == ProjectionKind::kSpherical) {
    ThrowInputError(source, who + " is a spherical camera, dense stereo needs pinhole images" + hint);
  }
  if (model.kind == ProjectionKind::kFisheye) {
    ThrowInputError(source, who + " is a fisheye camera, dense stereo needs pinhole images" + hint);
  }
  for (int idx : ExtraParamIndices(model)) {
    if (camera.params[idx] != 0.0) {
      ThrowInputError(source, Str(who, " has non-zero distortion (parameter ", idx, " = ",
                                  camera.params[idx], " of ", model.params_info, ")", hint));
    }
  }
  MvsCamera mvs;
  mvs.width = static_cast<int>(camera.width);
  mvs.height = static_cast<int>(camera.height);
  mvs.K << camera.params[model.fx_idx], 0, camera.params[model.cx_idx],  //
      0, camera.params[model.fy_idx], camera.params[model.cy_idx],       //
      0, 0, 1;
  mvs.R = image.RotationMatrix();
  mvs.t = image.tvec;
  return mvs;
}

}  // namespace wtmvs::bridge
