#include "model/synth/synth_workspace.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <glog/logging.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/workspace.h"
#include "colmap_bridge/ply_io.h"
#include "colmap_bridge/view_selection.h"
#include "model/synth/renderer.h"
#include "model/synth/texture_pool.h"
#include "model/train/mvsnet_io.h"

namespace wtmvs::synth {

using bridge::Str;

void SynthOptions::Check() const {
  bridge::CheckOption(num_images >= 2, Str("num_images must be >= 2, got ", num_images));
  bridge::CheckOption(width >= 16 && height >= 16, Str("image size must be at least 16x16, got ", width, "x", height));
  bridge::CheckOption(focal_factor > 0, "focal_factor must be > 0");
  bridge::CheckOption(radius > 0, "radius must be > 0");
  bridge::CheckOption(elevation_deg > 0 && elevation_deg < 90, "elevation_deg must be in (0, 90)");
  bridge::CheckOption(arc_deg > 0 && arc_deg <= 360, "arc_deg must be in (0, 360]");
  bridge::CheckOption(num_points >= 0, "num_points must be >= 0");
  bridge::CheckOption(noise_sigma >= 0, "noise_sigma must be >= 0");
  bridge::CheckOption(low_texture_share <= 1, Str("low_texture_share must be <= 1, got ", low_texture_share));
  bridge::CheckOption(scene_type == "object" || scene_type == "walk" || scene_type == "clutter",
                      Str("scene_type must be object, walk or clutter, got '", scene_type, "'"));
  bridge::CheckOption(appearance == "basic" || appearance == "rich" || appearance == "photo",
                      Str("appearance must be basic, rich or photo, got '", appearance, "'"));
  bridge::CheckOption(camera_rig.empty() || camera_rig == "arc" || camera_rig == "walk" || camera_rig == "random",
                      Str("camera_rig must be empty, arc, walk or random, got '", camera_rig, "'"));
  bridge::CheckOption(rig_min_spacing_deg > 0 && rig_min_spacing_deg <= rig_max_spacing_deg &&
                          rig_max_spacing_deg <= 120,
                      Str("rig spacing must satisfy 0 < min <= max <= 120 deg, got ", rig_min_spacing_deg, " and ",
                          rig_max_spacing_deg));
  if (!texture_split.empty()) ParseTextureSplit(texture_split);
  bridge::CheckOption(texture_path.empty() || bridge::DirExists(texture_path),
                      Str("texture_path '", texture_path, "' is not a folder"));
  bridge::CheckOption(walk_length > 0, "walk_length must be > 0");
}

namespace {

bridge::MvsCamera LookAt(const SynthOptions& options, const Eigen::Vector3d& center,
                         const Eigen::Vector3d& target, double roll = 0, double focal_factor = -1) {
  const Eigen::Vector3d z = (target - center).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Vector3d y = z.cross(x);
  if (roll != 0) {
    const Eigen::Vector3d xr = std::cos(roll) * x + std::sin(roll) * y;
    y = z.cross(xr);
    x = xr;
  }
  bridge::MvsCamera camera;
  camera.width = options.width;
  camera.height = options.height;
  const double f = (focal_factor > 0 ? focal_factor : options.focal_factor) * options.width;
  camera.K << f, 0, options.width / 2.0, 0, f, options.height / 2.0, 0, 0, 1;
  camera.R.row(0) = x;
  camera.R.row(1) = y;
  camera.R.row(2) = z;
  camera.t = -camera.R * center;
  return camera;
}

}  // namespace

std::vector<bridge::MvsCamera> MakeWalkCameras(const SynthOptions& options) {
  std::vector<bridge::MvsCamera> cameras;
  for (int i = 0; i < options.num_images; ++i) {
    const double x = options.walk_length * (static_cast<double>(i) / (options.num_images - 1) - 0.5);
    const Eigen::Vector3d center(x, -5.0, 1.8);
    cameras.push_back(LookAt(options, center, Eigen::Vector3d(0.5 * x, 3.5, 1.0)));
  }
  return cameras;
}

std::vector<bridge::MvsCamera> MakeArcCameras(const SynthOptions& options) {
  std::vector<bridge::MvsCamera> cameras;
  const Eigen::Vector3d target(0, 0, 0.3);
  const double elevation = options.elevation_deg * M_PI / 180.0;
  const double arc = options.arc_deg * M_PI / 180.0;
  for (int i = 0; i < options.num_images; ++i) {
    const double frac = options.arc_deg >= 360 ? static_cast<double>(i) / options.num_images
                                               : static_cast<double>(i) / (options.num_images - 1);
    const double azimuth = -arc / 2 + frac * arc - M_PI / 2;
    const Eigen::Vector3d center =
        target + options.radius * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                  std::cos(elevation) * std::sin(azimuth),
                                                  std::sin(elevation));
    cameras.push_back(LookAt(options, center, target));
  }
  return cameras;
}

namespace {

// Height of the scene's floor under (x, y): its heightfield, else z = 0.
double GroundHeight(const Scene& scene, double x, double y) {
  for (const auto& prim : scene.primitives) {
    if (prim.type == Primitive::Type::kHeightfield) return HeightfieldHeight(prim, x, y);
  }
  return 0.0;
}

}  // namespace

std::vector<bridge::MvsCamera> MakeRandomRigCameras(const SynthOptions& options, const Scene& scene,
                                                    std::string* description) {
  std::mt19937 rng(options.seed * 2246822519u + 3266489917u);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d cluster(0, 0, 1.2);
  const int n = options.num_images;
  const double kind = u(rng);
  // Log-uniform in [min, max] degrees; the v1 range 3-30 keeps its v1 draws.
  const double spacing = options.rig_min_spacing_deg *
                         std::pow(options.rig_max_spacing_deg / options.rig_min_spacing_deg, u(rng)) * M_PI / 180.0;
  const double focal = 0.6 + 0.9 * u(rng);
  const double azimuth0 = 2 * M_PI * u(rng);
  std::vector<Eigen::Vector3d> centers;
  std::vector<Eigen::Vector3d> targets;
  std::string what;
  if (kind < 0.55) {  // orbit: arc or ring
    const double radius = 4.0 + 2.5 * u(rng);
    const double elevation = (5.0 + 45.0 * u(rng)) * M_PI / 180.0;
    const bool ring = spacing * n >= 2 * M_PI;
    const double step = ring ? 2 * M_PI / n : spacing;
    for (int i = 0; i < n; ++i) {
      const double a = azimuth0 + step * i;
      centers.push_back(cluster + radius * Eigen::Vector3d(std::cos(elevation) * std::cos(a),
                                                           std::cos(elevation) * std::sin(a), std::sin(elevation)));
      targets.push_back(cluster);
    }
    what = Str(ring ? "ring " : "arc ", step * 180 / M_PI, " deg");
  } else if (kind < 0.8) {  // sideways walk, looking at the cluster's side
    const double dist = 3.8 + 1.7 * u(rng);
    const double half_max = std::sqrt(6.8 * 6.8 - dist * dist);
    const double step = std::min(2 * dist * std::tan(spacing / 2), 2 * half_max / std::max(1, n - 1));
    const Eigen::Vector3d back(std::cos(azimuth0), std::sin(azimuth0), 0), side(-back.y(), back.x(), 0);
    const double height = 0.6 + 1.8 * u(rng);
    for (int i = 0; i < n; ++i) {
      const double offset = step * (i - 0.5 * (n - 1));
      const Eigen::Vector3d c = dist * back + offset * side + Eigen::Vector3d(0, 0, height);
      centers.push_back(c);
      targets.push_back(c - back * dist + Eigen::Vector3d(0, 0, cluster.z() - height));
    }
    what = Str("sideways walk ", 2 * std::atan(step / (2 * dist)) * 180 / M_PI, " deg");
  } else {  // forward walk towards the cluster
    const double start = 5.5 + 1.3 * u(rng);
    const double end = 3.6 + (start - 4.1) * u(rng);
    const double height = 0.6 + 1.8 * u(rng);
    const Eigen::Vector3d back(std::cos(azimuth0), std::sin(azimuth0), 0);
    for (int i = 0; i < n; ++i) {
      const double dist = start + (end - start) * i / std::max(1, n - 1);
      centers.push_back(dist * back + Eigen::Vector3d(0, 0, height));
      targets.push_back(cluster);
    }
    what = Str("forward walk ", (start - end) / std::max(1, n - 1), " units");
  }
  std::vector<bridge::MvsCamera> cameras;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d c = centers[i] + 0.1 * Eigen::Vector3d(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1);
    c.z() = std::max(c.z(), GroundHeight(scene, c.x(), c.y()) + 0.3);
    const Eigen::Vector3d target =
        targets[i] + 0.4 * Eigen::Vector3d(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1);
    const double roll = (10.0 * M_PI / 180.0) * (2 * u(rng) - 1);
    cameras.push_back(LookAt(options, c, target, roll, focal));
  }
  if (description) *description = Str(what, ", focal ", focal, " x width");
  return cameras;
}

namespace {

// True if X is the first surface seen from the camera through its projection.
bool IsVisible(const Scene& scene, const bridge::MvsCamera& camera, const Eigen::Vector3d& X,
               Eigen::Vector3d* projection) {
  *projection = camera.Project(X);
  const Eigen::Vector3d& p = *projection;
  if (p.z() <= 0 || p.x() < 0 || p.y() < 0 || p.x() > camera.width - 1 || p.y() > camera.height - 1) {
    return false;
  }
  const Eigen::Vector3d origin = camera.Center();
  const double dist = (X - origin).norm();
  const auto hit = scene.Intersect(origin, (X - origin) / dist);
  return hit && std::abs(hit->t - dist) < 1e-6 * dist;
}

// Surface samples seen by >= 2 views become sparse points with exact tracks.
void AddSparsePoints(const Scene& scene, const std::vector<bridge::MvsCamera>& cameras,
                     const std::vector<RenderedView>& views, const SynthOptions& options,
                     bridge::SparseModel* model) {
  std::mt19937 rng(options.seed * 7919u + 1u);
  std::uniform_int_distribution<int> pick_view(0, options.num_images - 1);
  std::uniform_int_distribution<int> pick_col(0, options.width - 1);
  std::uniform_int_distribution<int> pick_row(0, options.height - 1);
  bridge::point3D_t next_id = 1;
  for (int s = 0; s < options.num_points; ++s) {
    const int v = pick_view(rng);
    const int col = pick_col(rng), row = pick_row(rng);
    const float depth = views[v].depth.At(row, col);
    if (depth <= 0) continue;
    const Eigen::Vector3d X = cameras[v].Unproject(col, row, depth);
    bridge::Point3D point;
    point.xyz = X;
    point.error = 0;
    std::vector<std::pair<int, Eigen::Vector3d>> seen;
    for (int j = 0; j < options.num_images; ++j) {
      Eigen::Vector3d p;
      if (IsVisible(scene, cameras[j], X, &p)) seen.emplace_back(j, p);
    }
    if (seen.size() < 2) continue;
    point.point3D_id = next_id++;
    const float* rgb = views[v].image.data.data();
    const size_t plane = static_cast<size_t>(options.width) * options.height;
    const size_t idx = static_cast<size_t>(row) * options.width + col;
    for (int c = 0; c < 3; ++c) point.color[c] = static_cast<uint8_t>(std::lround(255 * rgb[c * plane + idx]));
    for (const auto& [j, p] : seen) {
      bridge::Image& image = model->images.at(static_cast<bridge::image_t>(j + 1));
      bridge::Point2D point2D;
      point2D.x = p.x() + 0.5;  // SfM convention: pixel centres at +0.5
      point2D.y = p.y() + 0.5;
      point2D.point3D_id = point.point3D_id;
      point.track.push_back({image.image_id, static_cast<bridge::point2D_t>(image.points2D.size())});
      image.points2D.push_back(point2D);
    }
    model->points3D.emplace(point.point3D_id, std::move(point));
  }
}

}  // namespace

namespace {

Scene MakeScene(const SynthOptions& options) {
  if (options.scene_type == "walk") return MakeWalkScene(options.seed);
  if (options.scene_type == "clutter") return MakeClutterScene(options.seed);
  return MakeObjectScene(options.seed);
}

std::vector<bridge::MvsCamera> MakeCameras(const SynthOptions& options, const Scene& scene, std::string* rig) {
  std::string kind = options.camera_rig;
  if (kind.empty()) kind = options.scene_type == "walk" ? "walk" : (options.scene_type == "clutter" ? "random" : "arc");
  if (kind == "random") return MakeRandomRigCameras(options, scene, rig);
  *rig = kind == "walk" ? Str("walk ", options.walk_length, " units") : Str("arc ", options.arc_deg, " deg");
  return kind == "walk" ? MakeWalkCameras(options) : MakeArcCameras(options);
}

void ApplyAppearance(const SynthOptions& options, Scene* scene) {
  if (options.appearance == "basic") return;
  const bool photo = options.appearance == "photo";
  std::vector<bridge::RgbImage> textures;
  if (!options.texture_path.empty()) {
    textures = LoadTextures(options.texture_path);
  } else if (!options.texture_split.empty() || photo) {
    textures = TexturePool(ParseTextureSplit(options.texture_split.empty() ? "train" : options.texture_split));
  } else {
    textures = DefaultTextures();
  }
  AppearanceMix mix = photo ? PhotoMix() : RichMix();
  if (options.low_texture_share >= 0) mix = WithLowTextureShare(mix, options.low_texture_share);
  ApplyRichAppearance(options.seed, std::move(textures), scene, mix);
}

// Per-view rendering settings: v0 (basic), rich, or recipe v1 (photo: random
// light, shadows, exposure, white balance, noise, blur, JPEG per seed/view).
std::vector<RenderOptions> MakeRenderOptions(const SynthOptions& options) {
  const bool walk = options.scene_type == "walk";
  const bool rich = options.appearance == "rich";
  std::vector<RenderOptions> renders;
  if (options.appearance == "photo") {
    std::mt19937 rng(options.seed * 1597334677u + 12345u);
    std::uniform_real_distribution<double> u(0, 1);
    RenderOptions base;
    const double elevation = (25.0 + 55.0 * u(rng)) * M_PI / 180.0, azimuth = 2 * M_PI * u(rng);
    base.light_dir = Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                     std::sin(elevation));
    base.ambient = 0.2 + 0.3 * u(rng);
    base.shadows = true;
    base.noise_sigma = 0.003 + 0.017 * u(rng);
    const double sky = u(rng);
    base.background = Eigen::Vector3d(0.45 + 0.3 * sky, 0.55 + 0.25 * sky, 0.7 + 0.25 * u(rng));
    for (int i = 0; i < options.num_images; ++i) {
      RenderOptions render = base;
      render.exposure = 0.8 + 0.4 * u(rng);
      for (int c = 0; c < 3; ++c) render.white_balance(c) = 0.93 + 0.14 * u(rng);
      render.blur_sigma = u(rng) < 0.5 ? 0.0 : 0.3 + 0.7 * u(rng);
      render.jpeg_quality = u(rng) < 0.7 ? 50 + static_cast<int>(45 * u(rng)) : 0;
      render.noise_seed = options.seed * 1000u + static_cast<uint32_t>(i);
      renders.push_back(render);
    }
    return renders;
  }
  for (int i = 0; i < options.num_images; ++i) {
    RenderOptions render;
    render.exposure = 1.0 + (rich ? 0.18 : 0.08) * std::sin(1.7 * i + options.seed);
    render.noise_sigma = options.noise_sigma;
    render.noise_seed = options.seed * 1000u + static_cast<uint32_t>(i);
    if (rich) render.blur_sigma = 0.3 + 0.4 * (0.5 + 0.5 * std::sin(2.3 * i + 0.7 * options.seed));
    if (walk) render.background = Eigen::Vector3d(0.62, 0.72, 0.85);  // sky
    renders.push_back(render);
  }
  return renders;
}

}  // namespace

SynthResult SynthesizeScene(const SynthOptions& options) {
  options.Check();
  SynthResult result;
  result.scene = MakeScene(options);
  ApplyAppearance(options, &result.scene);
  result.cameras = MakeCameras(options, result.scene, &result.rig);
  const std::vector<RenderOptions> renders = MakeRenderOptions(options);
  for (int i = 0; i < options.num_images; ++i) {
    result.views.push_back(Render(result.scene, result.cameras[i], renders[i]));
    result.names.push_back(Str("view_", i < 10 ? "00" : (i < 100 ? "0" : ""), i, ".png"));
  }
  bridge::Camera camera;
  camera.camera_id = 1;
  camera.model_id = 1;  // PINHOLE
  camera.width = options.width;
  camera.height = options.height;
  const Eigen::Matrix3d& K = result.cameras[0].K;
  camera.params = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  result.model.cameras.emplace(1, camera);
  for (int i = 0; i < options.num_images; ++i) {
    bridge::Image image;
    image.image_id = static_cast<bridge::image_t>(i + 1);
    image.camera_id = 1;
    image.name = result.names[i];
    image.qvec = bridge::RotationMatrixToQuaternion(result.cameras[i].R);
    image.tvec = result.cameras[i].t;
    result.model.images.emplace(image.image_id, image);
  }
  AddSparsePoints(result.scene, result.cameras, result.views, options, &result.model);
  return result;
}

void WriteColmapWorkspace(const std::string& dir, const SynthResult& result, const SynthOptions& options) {
  bridge::CreateDirs(dir);
  WriteImages(bridge::JoinPaths(dir, "images"), result);
  bridge::WriteSparseModelBinary(bridge::JoinPaths(dir, "sparse"), result.model);
  const bridge::Workspace workspace(dir);
  workspace.CreateStereoDirs();
  std::vector<bridge::PatchMatchProblemSpec> problems;
  for (const auto& name : result.names) problems.push_back({name, bridge::PatchMatchProblemSpec::Sources::kAuto, 20, {}});
  bridge::WritePatchMatchConfig(workspace.PatchMatchConfigPath(), problems);
  bridge::WriteFusionConfig(workspace.FusionConfigPath(), result.names);
  for (size_t i = 0; i < result.views.size(); ++i) {
    const std::string& name = result.names[i];
    const RenderedView& view = result.views[i];
    bridge::WriteMat(bridge::JoinPaths(dir, "gt/depth_maps/" + name + ".bin"), view.depth, bridge::MapKind::kDepth);
    bridge::WriteMat(bridge::JoinPaths(dir, "gt/normal_maps/" + name + ".bin"), view.normal, bridge::MapKind::kNormal);
    if (options.write_gt_as_stereo) {
      bridge::WriteMat(workspace.DepthMapPath(name, bridge::InputType::kGeometric), view.depth, bridge::MapKind::kDepth);
      bridge::WriteMat(workspace.NormalMapPath(name, bridge::InputType::kGeometric), view.normal,
                       bridge::MapKind::kNormal);
    }
  }
  WriteGtPointCloud(bridge::JoinPaths(dir, "gt/points.ply"), result);
  LOG(INFO) << "Synthesized " << result.views.size() << " views of " << options.width << "x" << options.height
            << " and " << result.model.points3D.size() << " sparse points in " << dir;
}

SynthResult SynthesizeWorkspace(const std::string& dir, const SynthOptions& options) {
  SynthResult result = SynthesizeScene(options);
  WriteColmapWorkspace(dir, result, options);
  return result;
}

void WriteImages(const std::string& dir, const SynthResult& result) {
  for (size_t i = 0; i < result.views.size(); ++i) {
    bridge::WriteRgbImage(bridge::JoinPaths(dir, result.names[i]), result.views[i].image);
  }
}

void WriteBlendedMvsScene(const std::string& root, const std::string& scene, const SynthResult& result,
                          int num_src_images, bridge::ViewSelectionRule rule) {
  const std::string dir = bridge::JoinPaths(root, scene);
  bridge::DepthRangeOptions depth_options;
  const auto ranges = bridge::ComputeDepthRanges(result.model, depth_options, dir);
  bridge::ViewSelectionOptions view_options;
  view_options.rule = rule;
  view_options.num_src_images = num_src_images;
  bridge::WritePairFile(bridge::JoinPaths(dir, "cams/pair.txt"), result.model,
                        bridge::SelectSourceViews(result.model, view_options));
  for (size_t i = 0; i < result.views.size(); ++i) {
    char id[16];
    std::snprintf(id, sizeof(id), "%08zu", i);
    bridge::WriteRgbImage(bridge::JoinPaths(dir, Str("blended_images/", id, ".png")), result.views[i].image);
    train::WritePfm(bridge::JoinPaths(dir, Str("rendered_depth_maps/", id, ".pfm")), result.views[i].depth);
    train::MvsnetCamera cam;
    cam.intrinsic = result.cameras[i].K;
    cam.extrinsic.topLeftCorner<3, 3>() = result.cameras[i].R;
    cam.extrinsic.topRightCorner<3, 1>() = result.cameras[i].t;
    const bridge::DepthRange& range = ranges.at(static_cast<bridge::image_t>(i + 1));
    cam.depth_min = range.min;
    cam.depth_max = range.max;
    train::WriteMvsnetCamera(bridge::JoinPaths(dir, Str("cams/", id, "_cam.txt")), cam);
  }
}

void WriteGtPointCloud(const std::string& path, const SynthResult& result, int stride) {
  std::vector<bridge::PlyPoint> points;
  for (size_t i = 0; i < result.views.size(); ++i) {
    const RenderedView& view = result.views[i];
    const bridge::MvsCamera& camera = result.cameras[i];
    const size_t plane = static_cast<size_t>(view.image.width) * view.image.height;
    for (int r = 0; r < view.depth.height; r += stride) {
      for (int c = 0; c < view.depth.width; c += stride) {
        const float d = view.depth.At(r, c);
        if (d <= 0) continue;
        bridge::PlyPoint p;
        p.xyz = camera.Unproject(c, r, d).cast<float>();
        const Eigen::Vector3d n(view.normal.At(r, c, 0), view.normal.At(r, c, 1), view.normal.At(r, c, 2));
        p.normal = (camera.R.transpose() * n).cast<float>();
        for (int ch = 0; ch < 3; ++ch) {
          p.color[ch] = static_cast<uint8_t>(
              std::lround(255 * view.image.data[ch * plane + static_cast<size_t>(r) * view.image.width + c]));
        }
        points.push_back(p);
      }
    }
  }
  bridge::WritePly(path, points);
}

}  // namespace wtmvs::synth
