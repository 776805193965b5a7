#include "colmap_bridge/view_selection.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <glog/logging.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/math_utils.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mvs_camera.h"

namespace wtmvs::bridge {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// Angle at X between the rays to the two centres, folded to [0, 90] degrees,
// as COLMAP's CalculateTriangulationAngle.
double TriangulationAngleDeg(const Eigen::Vector3d& c1, const Eigen::Vector3d& c2,
                             const Eigen::Vector3d& X) {
  const double baseline2 = (c1 - c2).squaredNorm();
  const double r1 = (X - c1).norm();
  const double r2 = (X - c2).norm();
  const double denom = 2.0 * r1 * r2;
  if (denom == 0) return 0;
  const double cos_angle = std::clamp((r1 * r1 + r2 * r2 - baseline2) / denom, -1.0, 1.0);
  const double angle = std::acos(cos_angle);
  return std::min(angle, M_PI - angle) * kRadToDeg;
}

std::pair<image_t, image_t> Key(image_t a, image_t b) { return a < b ? std::make_pair(a, b) : std::make_pair(b, a); }

}  // namespace

ViewSelectionRule ParseViewSelectionRule(const std::string& name) {
  if (name == "colmap") return ViewSelectionRule::kColmap;
  if (name == "mvsnet") return ViewSelectionRule::kMvsnet;
  throw std::invalid_argument("unknown view selection rule '" + name + "' (colmap, mvsnet)");
}

DepthRangeRule ParseDepthRangeRule(const std::string& name) {
  if (name == "colmap") return DepthRangeRule::kColmap;
  if (name == "mvsnet") return DepthRangeRule::kMvsnet;
  throw std::invalid_argument("unknown depth range rule '" + name + "' (colmap, mvsnet)");
}

void ViewSelectionOptions::Check() const {
  CheckOption(num_src_images > 0, Str("num_src_images must be > 0, got ", num_src_images));
  CheckOption(min_triangulation_angle >= 0 && min_triangulation_angle < 90,
          Str("min_triangulation_angle must be in [0, 90) degrees, got ", min_triangulation_angle));
  CheckOption(mvsnet_sigma1 > 0 && mvsnet_sigma2 > 0, "mvsnet_sigma1 and mvsnet_sigma2 must be > 0");
}

void DepthRangeOptions::Check() const {
  CheckOption(min_num_points > 0, Str("min_num_points must be > 0, got ", min_num_points));
  if (depth_min > 0 && depth_max > 0) {
    CheckOption(depth_min < depth_max,
            Str("depth_min (", depth_min, ") must be smaller than depth_max (", depth_max, ")"));
  }
}

ViewGraph::ViewGraph(const SparseModel& model) {
  std::map<image_t, Eigen::Vector3d> centers;
  for (const auto& [id, image] : model.images) {
    centers[id] = image.ProjectionCenter();
    image_ids_.push_back(id);
  }
  std::vector<image_t> ids;
  for (const auto& [pid, point] : model.points3D) {
    ids.clear();
    for (const auto& el : point.track) ids.push_back(el.image_id);
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    for (size_t i = 0; i < ids.size(); ++i) {
      for (size_t j = i + 1; j < ids.size(); ++j) {
        angles_[{ids[i], ids[j]}].push_back(static_cast<float>(
            TriangulationAngleDeg(centers.at(ids[i]), centers.at(ids[j]), point.xyz)));
      }
    }
  }
}

const std::vector<float>* ViewGraph::Angles(image_t a, image_t b) const {
  const auto it = angles_.find(Key(a, b));
  return it == angles_.end() ? nullptr : &it->second;
}

int ViewGraph::NumShared(image_t a, image_t b) const {
  const auto* angles = Angles(a, b);
  return angles ? static_cast<int>(angles->size()) : 0;
}

double ViewGraph::AnglePercentile(image_t a, image_t b, double percentile) const {
  const auto* angles = Angles(a, b);
  if (angles == nullptr || angles->empty()) return 0;
  std::vector<float> sorted = *angles;
  const size_t idx = static_cast<size_t>(std::round(percentile / 100.0 * (sorted.size() - 1)));
  std::nth_element(sorted.begin(), sorted.begin() + idx, sorted.end());
  return sorted[idx];
}

double ViewGraph::MvsnetScore(image_t a, image_t b, const ViewSelectionOptions& options) const {
  const auto* angles = Angles(a, b);
  if (angles == nullptr) return 0;
  double score = 0;
  for (float theta : *angles) {
    const double sigma = theta <= options.mvsnet_theta0 ? options.mvsnet_sigma1 : options.mvsnet_sigma2;
    const double d = theta - options.mvsnet_theta0;
    score += std::exp(-d * d / (2 * sigma * sigma));
  }
  return score;
}

std::vector<std::pair<image_t, double>> ViewGraph::Rank(image_t ref,
                                                        const ViewSelectionOptions& options) const {
  std::vector<std::pair<image_t, double>> ranked;
  for (image_t other : image_ids_) {
    if (other == ref) continue;
    const int shared = NumShared(ref, other);
    if (shared == 0) continue;
    if (options.rule == ViewSelectionRule::kColmap) {
      if (AnglePercentile(ref, other, 75) >= options.min_triangulation_angle) {
        ranked.emplace_back(other, shared);
      }
    } else {
      ranked.emplace_back(other, MvsnetScore(ref, other, options));
    }
  }
  // Stable: ties keep model order, so results are deterministic.
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& x, const auto& y) { return x.second > y.second; });
  return ranked;
}

std::vector<SourceViews> SelectSourceViews(const SparseModel& model,
                                           const ViewSelectionOptions& options,
                                           const std::vector<PatchMatchProblemSpec>* specs,
                                           const std::string& specs_path) {
  options.Check();
  const ViewGraph graph(model);
  auto auto_select = [&](image_t ref) {
    SourceViews views;
    views.ref_id = ref;
    for (const auto& [id, score] : graph.Rank(ref, options)) {
      if (static_cast<int>(views.src_ids.size()) >= options.num_src_images) break;
      views.src_ids.push_back(id);
      views.scores.push_back(score);
    }
    return views;
  };

  std::vector<SourceViews> result;
  auto add = [&](SourceViews views) {
    if (views.src_ids.empty()) {
      LOG(WARNING) << "Ignoring reference image " << model.images.at(views.ref_id).name
                   << ", because it has no source images.";
      return;
    }
    result.push_back(std::move(views));
  };

  if (specs == nullptr) {
    for (const auto& [id, image] : model.images) add(auto_select(id));
    return result;
  }
  for (const auto& spec : *specs) {
    const image_t ref = model.ImageIdByName(spec.ref_name, specs_path);
    switch (spec.sources) {
      case PatchMatchProblemSpec::Sources::kAuto: add(auto_select(ref)); break;
      case PatchMatchProblemSpec::Sources::kAll: {
        SourceViews views;
        views.ref_id = ref;
        for (const auto& [id, image] : model.images) {
          if (id == ref) continue;
          views.src_ids.push_back(id);
          views.scores.push_back(graph.NumShared(ref, id));
        }
        add(std::move(views));
        break;
      }
      case PatchMatchProblemSpec::Sources::kList: {
        SourceViews views;
        views.ref_id = ref;
        for (const auto& name : spec.src_names) {
          const image_t id = model.ImageIdByName(name, specs_path);
          if (id == ref) {
            ThrowInputError(specs_path, Str("image '", name, "' lists itself as a source"));
          }
          views.src_ids.push_back(id);
          views.scores.push_back(graph.NumShared(ref, id));
        }
        add(std::move(views));
        break;
      }
    }
  }
  return result;
}

DepthRange DepthRangeFromDepths(std::vector<double> depths, DepthRangeRule rule) {
  CHECK(!depths.empty());
  std::sort(depths.begin(), depths.end());
  const size_t n = depths.size();
  DepthRange range;
  range.num_points = static_cast<int>(n);
  if (rule == DepthRangeRule::kColmap) {
    range.min = depths[static_cast<size_t>(n * 0.01)] * 0.75;
    range.max = depths[std::min(n - 1, static_cast<size_t>(n * 0.99))] * 1.25;
  } else {
    const size_t n_low = std::clamp<size_t>(static_cast<size_t>(n * 0.03), 1, n);
    const size_t n_high = std::clamp<size_t>(static_cast<size_t>(n * 0.10), std::min<size_t>(5, n), n);
    double low = 0, high = 0;
    for (size_t i = 0; i < n_low; ++i) low += depths[i];
    for (size_t i = n - n_high; i < n; ++i) high += depths[i];
    range.min = low / n_low;
    range.max = high / n_high;
  }
  return range;
}

std::map<image_t, std::vector<double>> TrackPointDepths(const SparseModel& model) {
  // One pass over the points: camera z of every track point, per image.
  std::map<image_t, std::vector<double>> track_depths;
  std::map<image_t, Eigen::Matrix3d> rotations;
  for (const auto& [id, image] : model.images) rotations[id] = image.RotationMatrix();
  std::vector<image_t> seen;
  for (const auto& [pid, point] : model.points3D) {
    seen.clear();
    for (const auto& el : point.track) {
      if (std::find(seen.begin(), seen.end(), el.image_id) != seen.end()) continue;
      seen.push_back(el.image_id);
      const double z = rotations.at(el.image_id).row(2).dot(point.xyz) + model.images.at(el.image_id).tvec(2);
      if (z > 0) track_depths[el.image_id].push_back(z);
    }
  }
  return track_depths;
}

double MedianSceneDepth(const SparseModel& model) {
  std::vector<double> all;
  for (const auto& [id, depths] : TrackPointDepths(model)) all.insert(all.end(), depths.begin(), depths.end());
  return all.empty() ? 0 : Median(std::move(all));
}

std::map<image_t, DepthRange> ComputeDepthRanges(const SparseModel& model,
                                                 const DepthRangeOptions& options,
                                                 const std::string& sparse_dir) {
  options.Check();
  std::map<image_t, DepthRange> ranges;
  std::vector<image_t> missing;
  std::map<image_t, std::vector<double>> track_depths = TrackPointDepths(model);
  for (const auto& [id, image] : model.images) {
    std::vector<double> depths = std::move(track_depths[id]);
    std::string origin = "track points";
    if (static_cast<int>(depths.size()) < options.min_num_points) {
      // Fallback 1: every sparse point inside the frustum (no occlusion test).
      const MvsCamera camera = MakeMvsCamera(model.cameras.at(image.camera_id), image, sparse_dir);
      depths.clear();
      for (const auto& [pid, point] : model.points3D) {
        const Eigen::Vector3d p = camera.Project(point.xyz);
        if (p(2) > 0 && p(0) >= 0 && p(1) >= 0 && p(0) < camera.width && p(1) < camera.height) {
          depths.push_back(p(2));
        }
      }
      origin = "frustum points";
    }
    if (static_cast<int>(depths.size()) < options.min_num_points) {
      missing.push_back(id);
      continue;
    }
    DepthRange range = DepthRangeFromDepths(std::move(depths), options.rule);
    range.origin = origin;
    if (origin != "track points") {
      LOG(WARNING) << image.name << ": only few of its own sparse points; depth range ["
                   << range.min << ", " << range.max << "] taken from " << range.num_points
                   << " sparse points inside its view";
    }
    ranges[id] = range;
  }
  if (!missing.empty() && ranges.empty() && !(options.depth_min > 0 && options.depth_max > 0)) {
    ThrowInputError(sparse_dir,
                    Str("no image has at least ", options.min_num_points,
                        " sparse points in view, so no depth range can be estimated; set the "
                        "depth range by hand (depth_min and depth_max options)"));
  }
  if (!missing.empty() && !ranges.empty()) {
    // Fallback 2: the median of the other images' ranges.
    std::vector<double> mins, maxs;
    for (const auto& [id, range] : ranges) {
      mins.push_back(range.min);
      maxs.push_back(range.max);
    }
    const double median_min = Median(mins), median_max = Median(maxs);
    for (image_t id : missing) {
      DepthRange range{median_min, median_max, 0, "median of other images"};
      LOG(WARNING) << model.images.at(id).name << ": fewer than " << options.min_num_points
                   << " sparse points in view; using the median depth range of the other images ["
                   << range.min << ", " << range.max << "]";
      ranges[id] = range;
    }
  }
  for (const auto& [id, image] : model.images) {
    DepthRange& range = ranges[id];
    if (options.depth_min > 0) range.min = options.depth_min;
    if (options.depth_max > 0) range.max = options.depth_max;
    if (options.depth_min > 0 || options.depth_max > 0) range.origin = "override";
    if (!(range.min > 0 && range.max > range.min)) {
      ThrowInputError(sparse_dir, Str("image '", image.name, "' has an empty depth range [",
                                      range.min, ", ", range.max, "] (", range.origin,
                                      "); set depth_min and depth_max"));
    }
  }
  return ranges;
}

void WritePairFile(const std::string& path, const SparseModel& model,
                   const std::vector<SourceViews>& views) {
  std::map<image_t, size_t> index;
  for (const auto& [id, image] : model.images) index.emplace(id, index.size());
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out << views.size() << "\n";
        for (const auto& v : views) {
          out << index.at(v.ref_id) << "\n" << v.src_ids.size();
          for (size_t i = 0; i < v.src_ids.size(); ++i) {
            out << " " << index.at(v.src_ids[i]) << " " << v.scores[i];
          }
          out << "\n";
        }
      },
      /*binary=*/false);
}

}  // namespace wtmvs::bridge
