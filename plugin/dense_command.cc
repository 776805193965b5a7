#include <map>
#include <sstream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "model/dense_controller.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"
#include "plugin/view_options.h"

namespace wtmvs::plugin {

int RunDense(int argc, char** argv) {
  model::DenseOptions options;
  ViewOptionArgs view_args;
  std::string image_names;
  OptionManager manager("dense");
  manager.AddRequiredOption("workspace_path", &options.workspace_path,
                            "Undistorted dense workspace (colmap image_undistorter --output_type COLMAP).");
  manager.AddDefaultOption("WTMVS.checkpoint", &options.checkpoint, "Network weights (colmap-wtmvs checkpoint).");
  AddViewOptions(&manager, &view_args);
  manager.AddDefaultOption("WTMVS.max_image_size", &options.max_image_size, "Longest network input side.");
  manager.AddDefaultOption("WTMVS.min_confidence", &options.min_confidence,
                           "Photometric maps: probability below which depth is 0.");
  manager.AddDefaultOption("WTMVS.filter_max_reproj_error", &options.geometric.max_reproj_error,
                           "Geometric filter: reprojection error (pixels).");
  manager.AddDefaultOption("WTMVS.filter_max_relative_depth_error", &options.geometric.max_relative_depth_error,
                           "Geometric filter: relative depth error.");
  manager.AddDefaultOption("WTMVS.filter_min_num_consistent", &options.geometric.min_num_consistent,
                           "Geometric filter: agreeing views (clamped to the sources available).");
  manager.AddDefaultOption("WTMVS.overwrite", &options.overwrite, "Recompute images whose outputs exist.");
  manager.AddDefaultOption("WTMVS.image_names", &image_names, "Comma-separated subset of reference images.");
  manager.AddDefaultOption("WTMVS.shard_index", &options.shard_index, "This machine's shard (0-based).");
  manager.AddDefaultOption("WTMVS.num_shards", &options.num_shards, "Number of shards sharing the workspace.");
  manager.AddDefaultOption("WTMVS.fusion", &options.fusion,
                           "auto (colmap stereo_fusion when found), colmap or none; writes WORKSPACE/fused.ply.");
  manager.AddDefaultOption("WTMVS.device", &options.device, "cpu, cuda or cuda:N.");
  // Pass-through to colmap stereo_fusion; "" keeps COLMAP's default.
  const char* kFusionOptions[] = {"max_reproj_error", "max_depth_error", "max_normal_error", "max_traversal_depth",
                                  "check_num_images", "num_threads", "use_cache", "cache_size", "max_image_size"};
  std::map<std::string, std::string> fusion_values;
  for (const char* name : kFusionOptions) {
    fusion_values[name] = "";
    manager.AddDefaultOption(std::string("StereoFusion.") + name, &fusion_values[name],
                             "Passed to colmap stereo_fusion (\"\": COLMAP's default).");
  }
  manager.AddDefaultOption("StereoFusion.min_num_pixels", &options.stereo_fusion.min_num_pixels,
                           "Passed to colmap stereo_fusion, clamped to the number of images + 1.");
  manager.AddDefaultOption("WTMVS.num_threads", &options.num_threads, "CPU threads (<= 0: all).");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    FinishViewOptions(&view_args);
    options.views = view_args.views;
    options.depth_range = view_args.depth;
    options.use_patch_match_cfg = view_args.use_patch_match_cfg;
    std::stringstream names(image_names);
    std::string name;
    while (std::getline(names, name, ',')) {
      if (!bridge::Trim(name).empty()) options.image_names.push_back(bridge::Trim(name));
    }
    for (const auto& [name, value] : fusion_values) {
      if (!value.empty()) options.stereo_fusion.stereo_fusion_options.emplace_back(name, value);
    }
    model::RunDense(options);
  });
}

}  // namespace wtmvs::plugin
