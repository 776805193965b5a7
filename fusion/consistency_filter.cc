#include "fusion/consistency_filter.h"

#include <cmath>

#include "colmap_bridge/errors.h"
#include "fusion/view_transform.h"

namespace wtmvs::fusion {

void ConsistencyFilterOptions::Check() const {
  bridge::CheckOption(max_reproj_error > 0, "max_reproj_error must be > 0");
  bridge::CheckOption(max_relative_depth_error > 0, "max_relative_depth_error must be > 0");
  bridge::CheckOption(min_num_consistent >= 1, "min_num_consistent must be >= 1");
  bridge::CheckOption(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 90,
                      "min_triangulation_angle_deg must be in [0, 90)");
}

bridge::Mat FilterDepthMap(size_t ref, const std::vector<DepthView>& views, const std::vector<size_t>& neighbours,
                           const ConsistencyFilterOptions& options, bridge::Mat* num_consistent) {
  options.Check();
  const bridge::Mat& depth = *views.at(ref).depth;
  const bridge::MvsCamera& camera = views[ref].camera;
  if (depth.width != camera.width || depth.height != camera.height) {
    throw std::invalid_argument("FilterDepthMap: camera size does not match the depth map");
  }
  std::vector<ViewTransform> to_src, to_ref;
  std::vector<Eigen::Vector3d> centres;  // the neighbours' camera centres in the reference's camera frame
  for (size_t n : neighbours) {
    to_src.push_back(MakeViewTransform(camera, views.at(n).camera));
    to_ref.push_back(MakeViewTransform(views[n].camera, camera));
    centres.push_back(camera.R * views[n].camera.Center() + camera.t);
  }
  const bool check_angle = options.min_triangulation_angle_deg > 0;
  const Eigen::Matrix3d K_inv = camera.K.inverse();
  const double max_cos_angle = std::cos(options.min_triangulation_angle_deg * M_PI / 180.0);
  // Whether the rays from the reference centre (the origin) and from `centre`
  // to the point x meet at the minimum angle or more.
  const auto wide_enough = [&](const Eigen::Vector3d& x, const Eigen::Vector3d& centre) {
    const Eigen::Vector3d from_source = x - centre;
    return x.dot(from_source) <= max_cos_angle * x.norm() * from_source.norm();
  };
  bridge::Mat out(depth.width, depth.height, 1, 0.f);
  if (num_consistent) *num_consistent = bridge::Mat(depth.width, depth.height, 1, 0.f);
  const double max_err2 = options.max_reproj_error * options.max_reproj_error;
  for (int r = 0; r < depth.height; ++r) {
    for (int c = 0; c < depth.width; ++c) {
      const double d = depth.At(r, c);
      if (!(d > 0)) continue;
      int agree = 0;
      // The reference point in its camera's frame, only where the angle is checked.
      const Eigen::Vector3d x = check_angle ? Eigen::Vector3d(d * (K_inv * Eigen::Vector3d(c, r, 1.0)))
                                            : Eigen::Vector3d::Zero();
      for (size_t k = 0; k < neighbours.size(); ++k) {
        if (check_angle && !wide_enough(x, centres[k])) continue;
        const bridge::Mat& src_depth = *views[neighbours[k]].depth;
        ViewTransform::Hit hit;
        if (!to_src[k].NearestPixel(c, r, d, src_depth.width, src_depth.height, &hit)) continue;
        const double ds = src_depth.At(hit.row, hit.col);
        if (!(ds > 0)) continue;
        const Eigen::Vector3d back = to_ref[k].Apply(hit.col, hit.row, ds);
        if (!(back.z() > 0)) continue;
        const double du = back.x() / back.z() - c, dv = back.y() / back.z() - r;
        if (du * du + dv * dv <= max_err2 && std::abs(back.z() - d) <= options.max_relative_depth_error * d) ++agree;
      }
      if (num_consistent) num_consistent->At(r, c) = static_cast<float>(agree);
      if (agree >= options.min_num_consistent) out.At(r, c) = static_cast<float>(d);
    }
  }
  return out;
}

}  // namespace wtmvs::fusion
