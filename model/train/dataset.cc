#include "model/train/dataset.h"

#include <algorithm>
#include <filesystem>
#include <numeric>
#include <stdexcept>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/image_io.h"
#include "model/image_tensor.h"
#include "model/train/mvsnet_io.h"

namespace wtmvs::train {

namespace fs = std::filesystem;
using bridge::Str;

void DatasetOptions::Check() const {
  bridge::CheckOption(num_views >= 2, Str("num_views must be >= 2, got ", num_views));
  bridge::CheckOption((height > 0) == (width > 0), "set both crop height and width, or neither");
  bridge::CheckOption(lighting >= -1 && lighting <= 6, "lighting must be -1 or 0..6");
  bridge::CheckOption(source_pool >= 0, Str("source_pool must be >= 0, got ", source_pool));
  bridge::CheckOption(min_num_views == 0 || (min_num_views >= 2 && min_num_views <= num_views),
                      Str("min_num_views must be 0 or in [2, num_views], got ", min_num_views));
}

namespace {

std::string Pad(int v, int digits) {
  std::string s = std::to_string(v);
  return std::string(std::max(0, digits - static_cast<int>(s.size())), '0') + s;
}

// How to find and normalise the files of one view.
struct ViewFiles {
  std::string image, camera, depth;
  double k_scale = 1;          // multiply K's first two rows
  bool halve_and_crop = false;  // DTU raw depth: x0.5 then centre crop to the image
  int depth_upsample = 1;       // DTU 1/4 depth: nearest x4
};

struct Item {
  std::string scene;
  int ref;
  std::vector<int> srcs;
};

std::vector<std::string> Scenes(const std::string& root, const std::string& dir, const std::string& suffix) {
  std::vector<std::string> scenes;
  const std::string list = bridge::JoinPaths(root, "list.txt");
  if (bridge::FileExists(list)) {
    for (const auto& line : bridge::ReadTextLines(list)) {
      const std::string s = bridge::Trim(line);
      if (!s.empty()) scenes.push_back(s);
    }
    return scenes;
  }
  if (!bridge::DirExists(dir)) bridge::ThrowInputError(dir, "dataset folder does not exist");
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && (suffix.empty() || (name.size() > suffix.size() &&
                                                    name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0))) {
      scenes.push_back(suffix.empty() ? name : name.substr(0, name.size() - suffix.size()));
    }
  }
  std::sort(scenes.begin(), scenes.end());
  if (scenes.empty()) bridge::ThrowInputError(dir, "no scenes found");
  return scenes;
}

class LayoutDataset : public MvsDataset {
 public:
  LayoutDataset(DatasetOptions options, std::vector<Item> items) : options_(options), items_(std::move(items)) {}
  size_t size() const override { return items_.size(); }

  MvsSample Get(size_t index, std::mt19937* rng) const override {
    const Item& item = items_.at(index);
    const int light = options_.lighting >= 0 ? options_.lighting : static_cast<int>((*rng)() % 7);
    const std::vector<int> ids = PickViews(item, rng);
    std::vector<torch::Tensor> images, Ks, Es, depths;
    MvsSample sample;
    int x0 = -1, y0 = -1;
    for (size_t v = 0; v < ids.size(); ++v) {
      const ViewFiles files = Files(item.scene, ids[v], light);
      bridge::RgbImage image = bridge::ReadRgbImage(files.image);
      MvsnetCamera camera = ReadMvsnetCamera(files.camera);
      camera.intrinsic.topRows(2) *= files.k_scale;
      torch::Tensor depth = model::MapToTensor(ReadPfm(files.depth));
      if (files.halve_and_crop) {
        depth = torch::nn::functional::interpolate(
                    depth.view({1, 1, depth.size(0), depth.size(1)}),
                    torch::nn::functional::InterpolateFuncOptions().scale_factor(std::vector<double>{0.5, 0.5}).mode(torch::kNearest))
                    .squeeze();
        const int64_t oy = (depth.size(0) - image.height) / 2, ox = (depth.size(1) - image.width) / 2;
        depth = depth.slice(0, oy, oy + image.height).slice(1, ox, ox + image.width);
      } else if (files.depth_upsample > 1) {
        depth = depth.repeat_interleave(files.depth_upsample, 0).repeat_interleave(files.depth_upsample, 1);
      }
      if (depth.size(0) != image.height || depth.size(1) != image.width) {
        bridge::ThrowInputError(files.depth, Str("depth map is ", depth.size(1), "x", depth.size(0), " but the image ",
                                                 files.image, " is ", image.width, "x", image.height));
      }
      torch::Tensor rgb = model::ImageToTensor(image);
      // Crop (same window for every view).
      const int h = options_.height > 0 ? std::min(options_.height, image.height) : image.height;
      const int w = options_.width > 0 ? std::min(options_.width, image.width) : image.width;
      if (x0 < 0) {
        x0 = options_.random_crop ? static_cast<int>((*rng)() % (image.width - w + 1)) : (image.width - w) / 2;
        y0 = options_.random_crop ? static_cast<int>((*rng)() % (image.height - h + 1)) : (image.height - h) / 2;
      }
      rgb = rgb.slice(1, y0, y0 + h).slice(2, x0, x0 + w);
      depth = depth.slice(0, y0, y0 + h).slice(1, x0, x0 + w);
      camera.intrinsic(0, 2) -= x0;
      camera.intrinsic(1, 2) -= y0;
      if (v == 0) {
        sample.depth_min = static_cast<float>(camera.depth_min);
        sample.depth_max = static_cast<float>(camera.depth_max);
      }
      images.push_back(rgb.contiguous());
      depths.push_back(depth.contiguous());
      Ks.push_back(torch::from_blob(Eigen::Matrix3f(camera.intrinsic.cast<float>().transpose()).data(), {3, 3}).clone());
      Es.push_back(torch::from_blob(Eigen::Matrix4f(camera.extrinsic.cast<float>().transpose()).data(), {4, 4}).clone());
    }
    sample.images = torch::stack(images);
    sample.depth = torch::stack(depths);
    sample.K = torch::stack(Ks);
    sample.E = torch::stack(Es);
    sample.id = item.scene + "/" + std::to_string(item.ref);
    return sample;
  }

 protected:
  virtual ViewFiles Files(const std::string& scene, int id, int light) const = 0;

  // Reference first, then num_views - 1 sources (min_num_views > 0: a number
  // drawn in [min_num_views, num_views], minus 1) in pair.txt's order: the
  // best ones, or (source_pool > 0) a random subset of the first source_pool.
  std::vector<int> PickViews(const Item& item, std::mt19937* rng) const {
    int num_views = options_.num_views;
    if (options_.min_num_views > 0 && options_.min_num_views < num_views) {
      num_views = std::uniform_int_distribution<int>(options_.min_num_views, num_views)(*rng);
    }
    const int needed = num_views - 1;
    if (static_cast<int>(item.srcs.size()) < needed) {
      throw std::runtime_error(Str(item.scene, "/", item.ref, " has only ", item.srcs.size(), " source views"));
    }
    const int pool = std::min<int>(item.srcs.size(), std::max(needed, options_.source_pool));
    std::vector<int> picked(pool);
    std::iota(picked.begin(), picked.end(), 0);
    if (pool > needed) {
      std::shuffle(picked.begin(), picked.end(), *rng);
      picked.resize(needed);
      std::sort(picked.begin(), picked.end());
    }
    std::vector<int> ids = {item.ref};
    for (int k = 0; k < needed; ++k) ids.push_back(item.srcs[picked[k]]);
    return ids;
  }

  DatasetOptions options_;
  std::vector<Item> items_;
};

class DtuDataset : public LayoutDataset {
 public:
  DtuDataset(const std::string& root, const DatasetOptions& options) : LayoutDataset(options, {}), root_(root) {
    const auto pairs = ReadPairFile(bridge::JoinPaths(root, "Cameras/pair.txt"));
    raw_ = bridge::DirExists(bridge::JoinPaths(root, "Depths_raw"));
    for (const auto& scene : Scenes(root, bridge::JoinPaths(root, "Rectified"), "_train")) {
      for (const auto& pair : pairs) items_.push_back({scene, pair.ref, pair.srcs});
    }
  }

 protected:
  ViewFiles Files(const std::string& scene, int id, int light) const override {
    ViewFiles f;
    f.image = bridge::JoinPaths(root_, Str("Rectified/", scene, "_train/rect_", Pad(id + 1, 3), "_", light, "_r5000.png"));
    f.camera = bridge::JoinPaths(root_, Str("Cameras/train/", Pad(id, 8), "_cam.txt"));
    f.k_scale = 4;
    if (raw_) {
      f.depth = bridge::JoinPaths(root_, Str("Depths_raw/", scene, "/depth_map_", Pad(id, 4), ".pfm"));
      f.halve_and_crop = true;
    } else {
      f.depth = bridge::JoinPaths(root_, Str("Depths/", scene, "_train/depth_map_", Pad(id, 4), ".pfm"));
      f.depth_upsample = 4;
    }
    return f;
  }

 private:
  std::string root_;
  bool raw_ = false;
};

class BlendedMvsDataset : public LayoutDataset {
 public:
  BlendedMvsDataset(const std::string& root, const DatasetOptions& options) : LayoutDataset(options, {}), root_(root) {
    for (const auto& scene : Scenes(root, root, "")) {
      for (const auto& pair : ReadPairFile(bridge::JoinPaths(root, scene + "/cams/pair.txt"))) {
        items_.push_back({scene, pair.ref, pair.srcs});
      }
    }
  }

 protected:
  ViewFiles Files(const std::string& scene, int id, int) const override {
    ViewFiles f;
    f.image = bridge::JoinPaths(root_, Str(scene, "/blended_images/", Pad(id, 8), ".jpg"));
    if (!bridge::FileExists(f.image)) f.image = bridge::JoinPaths(root_, Str(scene, "/blended_images/", Pad(id, 8), ".png"));
    f.camera = bridge::JoinPaths(root_, Str(scene, "/cams/", Pad(id, 8), "_cam.txt"));
    f.depth = bridge::JoinPaths(root_, Str(scene, "/rendered_depth_maps/", Pad(id, 8), ".pfm"));
    return f;
  }

 private:
  std::string root_;
};

}  // namespace

std::unique_ptr<MvsDataset> OpenDataset(const std::string& type, const std::string& root,
                                        const DatasetOptions& options) {
  options.Check();
  if (type == "dtu") return std::make_unique<DtuDataset>(root, options);
  if (type == "blendedmvs") return std::make_unique<BlendedMvsDataset>(root, options);
  throw std::invalid_argument("unknown dataset type '" + type + "' (dtu, blendedmvs)");
}

}  // namespace wtmvs::train
