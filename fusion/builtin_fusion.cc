#include "fusion/builtin_fusion.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ostream>
#include <map>
#include <queue>

#include <glog/logging.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/image_io.h"
#include "colmap_bridge/math_utils.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/ply_io.h"
#include "colmap_bridge/view_selection.h"
#include "colmap_bridge/workspace.h"

namespace wtmvs::fusion {

using bridge::Str;

void BuiltinFusionOptions::Check() const {
  bridge::CheckOption(mode == "standard" || mode == "dynamic",
                      Str("Fusion.mode must be standard or dynamic, got '", mode, "'"));
  bridge::CheckOption(input_type == "geometric" || input_type == "photometric",
                      Str("input_type must be geometric or photometric, got '", input_type, "'"));
  bridge::CheckOption(min_num_pixels >= 1, "min_num_pixels must be >= 1");
  bridge::CheckOption(max_num_pixels >= min_num_pixels, "max_num_pixels must be >= min_num_pixels");
  bridge::CheckOption(max_traversal_depth >= 1, "max_traversal_depth must be >= 1");
  bridge::CheckOption(max_reproj_error > 0 && max_depth_error > 0, "error limits must be > 0");
  bridge::CheckOption(max_normal_error > 0 && max_normal_error <= 180, "max_normal_error must be in (0, 180]");
  bridge::CheckOption(check_num_images >= 1, "check_num_images must be >= 1");
}

namespace {

// One fused image at its map size.
struct FusionView {
  std::string name;
  int model_index = 0;  // MVS image index (model order)
  bridge::MvsCamera camera;  // K scaled to the maps
  bridge::Mat depth, normal;
  bridge::RgbImage image;  // resized to the maps
  std::vector<uint8_t> fused;
  std::vector<int> neighbours;  // indices into the view list

  size_t Pixel(int row, int col) const { return static_cast<size_t>(row) * depth.width + col; }
  Eigen::Vector3d WorldNormal(int row, int col) const {
    const Eigen::Vector3d n(normal.At(row, col, 0), normal.At(row, col, 1), normal.At(row, col, 2));
    return camera.R.transpose() * n;
  }
  std::array<uint8_t, 3> Color(int row, int col) const {
    const size_t plane = static_cast<size_t>(image.width) * image.height;
    std::array<uint8_t, 3> c{};
    for (int ch = 0; ch < 3; ++ch) {
      c[ch] = static_cast<uint8_t>(std::lround(255 * std::clamp(image.data[ch * plane + Pixel(row, col)], 0.f, 1.f)));
    }
    return c;
  }
};

std::vector<FusionView> LoadViews(const bridge::Workspace& ws, const BuiltinFusionOptions& options) {
  const bridge::SparseModel& model = ws.Model();
  const bridge::InputType type = bridge::ParseInputType(options.input_type);
  const std::vector<std::string> names = ws.ReadCheckedFusionConfig();
  std::map<std::string, bridge::image_t> ids;
  std::map<std::string, int> model_index;
  int index = 0;
  for (const auto& [id, image] : model.images) {
    ids[image.name] = id;
    model_index[image.name] = index++;
  }
  std::vector<FusionView> views;
  for (const auto& name : names) {
    const bridge::Image& image = model.images.at(ids.at(name));
    FusionView v;
    v.name = name;
    v.model_index = model_index.at(name);
    bridge::DepthNormal maps = bridge::ReadDepthAndNormal(ws.DepthMapPath(name, type), ws.NormalMapPath(name, type));
    v.depth = std::move(maps.depth);
    v.normal = std::move(maps.normal);
    v.camera = bridge::MakeMvsCamera(model.cameras.at(image.camera_id), image, ws.SparseDir())
                   .Rescaled(v.depth.width, v.depth.height);
    v.image = bridge::ReadRgbImage(ws.ImagePath(name));
    if (v.image.width != v.depth.width || v.image.height != v.depth.height) {
      v.image = bridge::ResizeRgbImage(v.image, v.depth.width, v.depth.height);
    }
    v.fused.assign(static_cast<size_t>(v.depth.width) * v.depth.height, 0);
    views.push_back(std::move(v));
  }
  // Overlapping images by shared sparse points, best first (COLMAP's rule).
  const bridge::ViewGraph graph(model);
  for (auto& v : views) {
    std::vector<std::pair<int, int>> ranked;  // (shared, view index)
    for (size_t j = 0; j < views.size(); ++j) {
      if (views[j].name == v.name) continue;
      const int shared = graph.NumShared(ids.at(v.name), ids.at(views[j].name));
      if (shared > 0) ranked.emplace_back(shared, static_cast<int>(j));
    }
    std::stable_sort(ranked.begin(), ranked.end(), [](auto& a, auto& b) { return a.first > b.first; });
    for (size_t k = 0; k < ranked.size() && static_cast<int>(k) < options.check_num_images; ++k) {
      v.neighbours.push_back(ranked[k].second);
    }
  }
  return views;
}

struct FusedPoint {
  bridge::PlyPoint ply;
  std::vector<uint32_t> visibility;  // MVS image indices, ascending
};

FusedPoint MakePoint(const std::vector<Eigen::Vector3d>& xyz, const std::vector<Eigen::Vector3d>& normals,
                     const std::vector<std::array<uint8_t, 3>>& colors, std::vector<uint32_t> visibility) {
  FusedPoint p;
  std::vector<double> values(xyz.size());
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < xyz.size(); ++i) values[i] = xyz[i](a);
    p.ply.xyz(a) = static_cast<float>(bridge::Median(values));
    for (size_t i = 0; i < normals.size(); ++i) values[i] = normals[i](a);
    p.ply.normal(a) = static_cast<float>(bridge::Median(values));
    for (size_t i = 0; i < colors.size(); ++i) values[i] = colors[i][a];
    p.ply.color[a] = static_cast<uint8_t>(std::lround(bridge::Median(values)));
  }
  const float n = p.ply.normal.norm();
  if (n > 1e-12f) p.ply.normal /= n;
  std::sort(visibility.begin(), visibility.end());
  visibility.erase(std::unique(visibility.begin(), visibility.end()), visibility.end());
  p.visibility = std::move(visibility);
  return p;
}

// COLMAP's traversal from views[v] pixel (row, col).
void FuseFrom(std::vector<FusionView>& views, int v0, int row0, int col0, const BuiltinFusionOptions& options,
              std::vector<FusedPoint>* out) {
  struct Item { int view, row, col, depth; };
  std::queue<Item> queue;
  queue.push({v0, row0, col0, 0});
  const double max_reproj_sq = options.max_reproj_error * options.max_reproj_error;
  const double min_cos = std::cos(options.max_normal_error * M_PI / 180.0);
  std::vector<Eigen::Vector3d> xyz, normals;
  std::vector<std::array<uint8_t, 3>> colors;
  std::vector<uint32_t> visibility;
  Eigen::Vector3d ref_point, ref_normal;
  while (!queue.empty() && static_cast<int>(xyz.size()) < options.max_num_pixels) {
    const Item item = queue.front();
    queue.pop();
    FusionView& view = views[item.view];
    const size_t pixel = view.Pixel(item.row, item.col);
    if (view.fused[pixel]) continue;
    const float d = view.depth.At(item.row, item.col);
    if (!(d > 0)) continue;
    const Eigen::Vector3d normal = view.WorldNormal(item.row, item.col);
    if (xyz.empty()) {
      ref_point = view.camera.Unproject(item.col, item.row, d);
      ref_normal = normal;
    } else {
      const Eigen::Vector3d p = view.camera.Project(ref_point);
      if (p.z() <= 0) continue;
      const double du = p.x() - item.col, dv = p.y() - item.row;
      if (du * du + dv * dv > max_reproj_sq) continue;
      if (std::abs(p.z() - d) / d > options.max_depth_error) continue;
      if (ref_normal.dot(normal) < min_cos) continue;
    }
    view.fused[pixel] = 1;
    const Eigen::Vector3d X = view.camera.Unproject(item.col, item.row, d);
    xyz.push_back(X);
    normals.push_back(normal);
    colors.push_back(view.Color(item.row, item.col));
    visibility.push_back(static_cast<uint32_t>(view.model_index));
    if (item.depth >= options.max_traversal_depth) continue;
    for (int n : view.neighbours) {
      const FusionView& other = views[n];
      const Eigen::Vector3d p = other.camera.Project(X);
      if (p.z() <= 0) continue;
      const int col = static_cast<int>(std::lround(p.x())), row = static_cast<int>(std::lround(p.y()));
      if (col < 0 || row < 0 || col >= other.depth.width || row >= other.depth.height) continue;
      if (other.fused[other.Pixel(row, col)]) continue;
      queue.push({n, row, col, item.depth + 1});
    }
  }
  if (static_cast<int>(xyz.size()) >= options.min_num_pixels) {
    out->push_back(MakePoint(xyz, normals, colors, std::move(visibility)));
  }
}

std::vector<FusedPoint> FuseStandard(std::vector<FusionView>& views, const BuiltinFusionOptions& options) {
  std::vector<FusedPoint> points;
  for (size_t v = 0; v < views.size(); ++v) {
    for (int row = 0; row < views[v].depth.height; ++row) {
      for (int col = 0; col < views[v].depth.width; ++col) {
        if (!views[v].fused[views[v].Pixel(row, col)] && views[v].depth.At(row, col) > 0) {
          FuseFrom(views, static_cast<int>(v), row, col, options, &points);
        }
      }
    }
  }
  return points;
}

std::vector<FusedPoint> FuseDynamic(const std::vector<FusionView>& views, const BuiltinFusionOptions& options) {
  std::vector<FusedPoint> points;
  for (const FusionView& view : views) {
    const int max_n = static_cast<int>(view.neighbours.size());
    for (int row = 0; row < view.depth.height; ++row) {
      for (int col = 0; col < view.depth.width; ++col) {
        const float d = view.depth.At(row, col);
        if (!(d > 0)) continue;
        const Eigen::Vector3d X = view.camera.Unproject(col, row, d);
        // Per neighbour: reprojection error of the round trip and relative depth error.
        std::vector<std::pair<double, double>> errors;
        std::vector<Eigen::Vector3d> agreeing;
        std::vector<uint32_t> visibility = {static_cast<uint32_t>(view.model_index)};
        for (int n : view.neighbours) {
          const FusionView& other = views[n];
          const Eigen::Vector3d p = other.camera.Project(X);
          if (p.z() <= 0) continue;
          const int c = static_cast<int>(std::lround(p.x())), r = static_cast<int>(std::lround(p.y()));
          if (c < 0 || r < 0 || c >= other.depth.width || r >= other.depth.height) continue;
          const float d2 = other.depth.At(r, c);
          if (!(d2 > 0)) continue;
          const Eigen::Vector3d Y = other.camera.Unproject(c, r, d2);
          const Eigen::Vector3d back = view.camera.Project(Y);
          const double reproj = std::hypot(back.x() - col, back.y() - row);
          const double rel = std::abs(back.z() - d) / d;
          errors.emplace_back(reproj, rel);
          agreeing.push_back(Y);
          visibility.push_back(static_cast<uint32_t>(other.model_index));
        }
        int best_n = 0;
        for (int n = 2; n <= max_n; ++n) {
          int count = 0;
          for (const auto& [reproj, rel] : errors) {
            count += reproj <= n * options.max_reproj_error / 4 && rel <= n * options.max_depth_error / 4;
          }
          if (count >= n) best_n = n;
        }
        if (best_n == 0 || best_n + 1 < std::min(options.min_num_pixels, max_n + 1)) continue;
        const double reproj_limit = best_n * options.max_reproj_error / 4;
        const double depth_limit = best_n * options.max_depth_error / 4;
        Eigen::Vector3d sum = X;
        std::vector<uint32_t> vis = {visibility[0]};
        for (size_t k = 0; k < errors.size(); ++k) {
          if (errors[k].first <= reproj_limit && errors[k].second <= depth_limit) {
            sum += agreeing[k];
            vis.push_back(visibility[k + 1]);
          }
        }
        FusedPoint p = MakePoint({sum / static_cast<double>(vis.size())}, {view.WorldNormal(row, col)},
                                 {view.Color(row, col)}, vis);
        points.push_back(std::move(p));
      }
    }
  }
  return points;
}

void WriteVisibility(const std::string& path, const std::vector<FusedPoint>& points) {
  std::vector<uint8_t> bytes;
  auto put = [&bytes](const void* data, size_t n) {
    const uint8_t* p = static_cast<const uint8_t*>(data);
    bytes.insert(bytes.end(), p, p + n);
  };
  const uint64_t count = points.size();
  put(&count, sizeof(count));
  for (const auto& p : points) {
    const uint32_t k = static_cast<uint32_t>(p.visibility.size());
    put(&k, sizeof(k));
    put(p.visibility.data(), sizeof(uint32_t) * k);
  }
  bridge::WriteFileAtomically(path, [&bytes](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace

BuiltinFusionResult RunBuiltinFusion(const std::string& workspace_path, const std::string& output_path,
                                     const BuiltinFusionOptions& options_in) {
  options_in.Check();
  const bridge::Workspace ws(workspace_path);
  std::vector<FusionView> views = LoadViews(ws, options_in);
  BuiltinFusionOptions options = options_in;
  options.min_num_pixels = std::min(options.min_num_pixels, static_cast<int>(views.size()) + 1);
  const std::vector<FusedPoint> points =
      options.mode == "standard" ? FuseStandard(views, options) : FuseDynamic(views, options);
  std::vector<bridge::PlyPoint> ply;
  ply.reserve(points.size());
  for (const auto& p : points) ply.push_back(p.ply);
  bridge::WritePly(output_path, ply);
  WriteVisibility(output_path + ".vis", points);
  LOG(INFO) << "Built-in fusion (" << options.mode << ", " << options.input_type << " maps) of " << views.size()
            << " images: " << points.size() << " points -> " << output_path;
  BuiltinFusionResult result;
  result.num_points = points.size();
  result.num_images = static_cast<int>(views.size());
  return result;
}

}  // namespace wtmvs::fusion
